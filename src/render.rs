//! `cataglyph render`: images of the textured worlds.

use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use cataglyph_app::world::{load_scene, load_world, scene_of, unreachable_places, with_threads};
use cataglyph_core::geometry::ImageGeometry;
use cataglyph_core::Pinhole;
use cataglyph_core::Pose2;
use cataglyph_render::{presets, render_grid, save_png, GridSpec, Supersample};
use clap::{Args, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};

#[derive(Subcommand)]
pub enum RenderCommand {
    /// One panorama (or mirror image) at a pose; its geometry is written beside it as JSON.
    ///
    /// Example: cataglyph render panorama --world robot-lab --at 7,3,90 --out pano.png
    #[command(allow_negative_numbers = true)]
    Panorama {
        #[command(flatten)]
        world: WorldArg,
        /// Position and heading: X,Y[,HEADING_DEG] (metres, degrees).
        #[arg(long, value_parser = parse_at)]
        at: (f64, f64, f64),
        #[command(flatten)]
        camera: CameraArgs,
        /// Output PNG.
        #[arg(long)]
        out: PathBuf,
    },
    /// A grid of panoramas into a data set (images, database_entries.csv, dataset.json).
    ///
    /// Example: cataglyph render grid --world square-room --nx 4 --ny 3 --spacing 0.6 --out grid/
    #[command(allow_negative_numbers = true)]
    Grid {
        #[command(flatten)]
        world: WorldArg,
        /// Places along x.
        #[arg(long)]
        nx: u32,
        /// Places along y.
        #[arg(long)]
        ny: u32,
        /// Distance between places, metres.
        #[arg(long)]
        spacing: f64,
        /// Position of the first place X,Y (default: the grid centred in the room;
        /// for vardy-lab worlds the grid's own corner).
        #[arg(long, value_parser = parse_xy)]
        origin: Option<(f64, f64)>,
        /// Compass heading of every panorama, degrees.
        #[arg(long, default_value = "0")]
        heading: f64,
        #[command(flatten)]
        camera: CameraArgs,
        /// Refuse a grid with a place that the robot cannot use (closer to a
        /// wall or a box than its radius, or walled in: no way from it to
        /// another place keeps the avoidance's clearance) instead of warning.
        #[arg(long)]
        strict: bool,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
    },
    /// The pinhole views a camera on a pan-tilt unit takes while panning, with K and the pans in views.json.
    ///
    /// Example: cataglyph render views --world robot-lab --at 7,3 --pans 0:340:20 --fov 60 --size 640x480 --out views/
    #[command(allow_negative_numbers = true)]
    Views {
        #[command(flatten)]
        world: WorldArg,
        /// Position and heading of the robot: X,Y[,HEADING_DEG].
        #[arg(long, value_parser = parse_at)]
        at: (f64, f64, f64),
        /// Pan angles START:STOP:STEP in degrees (STOP included when reached).
        #[arg(long, value_parser = parse_pans)]
        pans: Pans,
        /// Tilt of the camera, degrees (up positive).
        #[arg(long, default_value = "0")]
        tilt: f64,
        /// Horizontal field of view, degrees.
        #[arg(long)]
        fov: f64,
        /// Image size WxH.
        #[arg(long, value_parser = parse_size)]
        size: (u32, u32),
        /// Camera height, metres.
        #[arg(long, default_value = "1.0")]
        camera_height: f64,
        /// Rays per pixel along each axis (1 to 8).
        #[arg(long, default_value = "2")]
        supersample: u32,
        /// Worker threads (default: all cores).
        #[arg(long)]
        threads: Option<usize>,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
    },
}

/// Which world.
#[derive(Args)]
pub struct WorldArg {
    /// A preset name or a world JSON file.
    #[arg(long)]
    world: String,
}

/// The panoramic camera.
#[derive(Args)]
pub struct CameraArgs {
    /// Panorama width in pixels (one full turn).
    #[arg(long, default_value = "1440")]
    width: u32,
    /// Panorama rows.
    #[arg(long, default_value = "360")]
    rows: u32,
    /// Vertical field of view, degrees.
    #[arg(long, default_value = "90")]
    vfov: f64,
    /// Render the mirror (catadioptric) ring image instead of a cylindrical panorama.
    #[arg(long)]
    mirror: bool,
    /// Side of the square mirror image, pixels.
    #[arg(long, default_value = "480")]
    mirror_size: u32,
    /// Camera height, metres.
    #[arg(long, default_value = "1.0")]
    camera_height: f64,
    /// Rays per pixel along each axis (1 to 8).
    #[arg(long, default_value = "2")]
    supersample: u32,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
}

impl CameraArgs {
    fn geometry(&self) -> Result<ImageGeometry> {
        let g = if self.mirror {
            ImageGeometry::vardy_mirror(self.mirror_size)
        } else {
            if !(self.vfov > 0.0 && self.vfov < 180.0) {
                bail!(
                    "--vfov must be above 0 and below 180 degrees, got {}",
                    self.vfov
                );
            }
            ImageGeometry::cylindrical(self.width, self.rows, self.vfov.to_radians())
        };
        g.validate()?;
        Ok(g)
    }
}

fn parse_numbers(s: &str, sep: char, what: &str) -> Result<Vec<f64>, String> {
    s.split(sep)
        .map(|p| {
            p.trim()
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| format!("'{s}' is not {what}"))
        })
        .collect()
}

fn parse_at(s: &str) -> Result<(f64, f64, f64), String> {
    match parse_numbers(s, ',', "X,Y[,HEADING_DEG]")?[..] {
        [x, y] => Ok((x, y, 0.0)),
        [x, y, h] => Ok((x, y, h)),
        _ => Err(format!("'{s}' is not X,Y[,HEADING_DEG]")),
    }
}

fn parse_xy(s: &str) -> Result<(f64, f64), String> {
    match parse_numbers(s, ',', "X,Y")?[..] {
        [x, y] => Ok((x, y)),
        _ => Err(format!("'{s}' is not X,Y")),
    }
}

fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let err = || format!("'{s}' is not WxH (e.g. 640x480)");
    let (w, h) = s.split_once(['x', 'X']).ok_or_else(err)?;
    let (w, h): (u32, u32) = (
        w.trim().parse().map_err(|_| err())?,
        h.trim().parse().map_err(|_| err())?,
    );
    if w == 0 || h == 0 {
        return Err(err());
    }
    Ok((w, h))
}

/// Pan angles, degrees.
#[derive(Clone)]
pub struct Pans(Vec<f64>);

/// START:STOP:STEP degrees -> the pans, STOP included when reached.
fn parse_pans(s: &str) -> Result<Pans, String> {
    let [start, stop, step] = parse_numbers(s, ':', "START:STOP:STEP")?[..] else {
        return Err(format!("'{s}' is not START:STOP:STEP"));
    };
    if step == 0.0 || (stop - start) * step < 0.0 {
        return Err(format!(
            "'{s}': STEP must be non-zero and go from START towards STOP"
        ));
    }
    let n = ((stop - start) / step + 1e-9).floor() as usize + 1;
    if n > 10_000 {
        return Err(format!("'{s}' gives {n} views; at most 10000"));
    }
    Ok(Pans((0..n).map(|i| start + step * i as f64).collect()))
}

pub fn run(cmd: RenderCommand) -> Result<()> {
    match cmd {
        RenderCommand::Panorama {
            world,
            at,
            camera,
            out,
        } => {
            let scene = load_scene(&world.world)?;
            let geometry = camera.geometry()?;
            let ss = Supersample::new(camera.supersample)?;
            let pose = Pose2::new(at.0, at.1, at.2.to_radians());
            let img = with_threads(camera.threads, || {
                Ok(scene.render_panorama(&pose, camera.camera_height, &geometry, ss)?)
            })?;
            save_png(&img, &out).with_context(|| format!("writing {}", out.display()))?;
            let geo_path = out.with_extension("json");
            let geo = serde_json::json!({ "geometry": geometry, "source": cataglyph_core::dataset::ImageSource::Rendered { world: scene.name.clone(), detail: format!(" at {at:?}") } });
            std::fs::write(&geo_path, serde_json::to_string_pretty(&geo)?)
                .with_context(|| format!("writing {}", geo_path.display()))?;
            eprintln!("wrote {} and {}", out.display(), geo_path.display());
            Ok(())
        }
        RenderCommand::Grid {
            world,
            nx,
            ny,
            spacing,
            origin,
            heading,
            camera,
            strict,
            out,
        } => {
            let (plan, dir) = load_world(&world.world)?;
            let scene = scene_of(&plan, dir.as_deref())?;
            let [w, l, _] = scene.size();
            let origin = match origin {
                Some((x, y)) => [x, y],
                None if world.world.starts_with("vardy-lab") => presets::VARDY_GRID_ORIGIN,
                None => [
                    (w - f64::from(nx.saturating_sub(1)) * spacing) / 2.0,
                    (l - f64::from(ny.saturating_sub(1)) * spacing) / 2.0,
                ],
            };
            let spec = GridSpec {
                nx,
                ny,
                spacing,
                origin,
                heading: heading.to_radians(),
                camera_height: camera.camera_height,
                geometry: camera.geometry()?,
                supersample: Supersample::new(camera.supersample)?,
            };
            let places: Vec<(String, f64, f64)> = spec
                .places()
                .into_iter()
                .map(|(ix, iy, p)| (format!("{ix}_{iy}"), p.x, p.y))
                .collect();
            let unreachable = unreachable_places(&plan, &places)?;
            if strict && !unreachable.is_empty() {
                bail!(
                    "{} of the grid's places are unreachable (--strict): {}",
                    unreachable.len(),
                    unreachable[0]
                );
            }
            let bar = ProgressBar::new(u64::from(nx) * u64::from(ny)).with_style(
                ProgressStyle::with_template(
                    "rendering [{bar:30}] {pos}/{len} panoramas ({elapsed}, {eta} left)",
                )
                .expect("static template")
                .progress_chars("=> "),
            );
            let ds = with_threads(camera.threads, || {
                Ok(render_grid(&scene, &spec, &out, |done, _| {
                    bar.set_position(done as u64)
                })?)
            })?;
            bar.finish_and_clear();
            for u in &unreachable {
                eprintln!("warning: {u}");
            }
            eprintln!(
                "wrote {} panoramas of '{}' to {}",
                ds.entries.len(),
                scene.name,
                out.display()
            );
            Ok(())
        }
        RenderCommand::Views {
            world,
            at,
            pans,
            tilt,
            fov,
            size,
            camera_height,
            supersample,
            threads,
            out,
        } => {
            let scene = load_scene(&world.world)?;
            if !(fov > 0.0 && fov < 180.0) {
                bail!("--fov must be above 0 and below 180 degrees, got {fov}");
            }
            let k = Pinhole::from_hfov(size.0, size.1, fov.to_radians());
            let ss = Supersample::new(supersample)?;
            let pose = Pose2::new(at.0, at.1, at.2.to_radians());
            std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
            let mut views = Vec::new();
            with_threads(threads, || {
                for (i, pan) in pans.0.iter().enumerate() {
                    let img = scene.render_pinhole(
                        &pose,
                        camera_height,
                        pan.to_radians(),
                        tilt.to_radians(),
                        &k,
                        ss,
                    )?;
                    let file = format!("view_{i:03}.png");
                    let path = out.join(&file);
                    save_png(&img, &path).with_context(|| format!("writing {}", path.display()))?;
                    views.push(
                        serde_json::json!({ "file": file, "pan_deg": pan, "tilt_deg": tilt }),
                    );
                }
                Ok(())
            })?;
            let index = serde_json::json!({
                "world": scene.name,
                "at": { "x": at.0, "y": at.1, "heading_deg": at.2 },
                "camera_height": camera_height,
                "K": k.matrix(),
                "width": size.0,
                "height": size.1,
                "views": views,
            });
            let path = out.join("views.json");
            std::fs::write(&path, serde_json::to_string_pretty(&index)?)
                .with_context(|| format!("writing {}", path.display()))?;
            eprintln!("wrote {} views and {}", pans.0.len(), path.display());
            Ok(())
        }
    }
}
