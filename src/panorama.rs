//! `cataglyph panorama`: panoramas from a rotating camera's images (stitched)
//! or from a camera under a mirror (unwrapped).

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use cataglyph_core::geometry::ImageGeometry;
use cataglyph_panorama::features::{sweep_features, DetectorKind, Extractor};
use cataglyph_panorama::mirror::unwrap;
use cataglyph_panorama::{stitch, temp_name, GainOptions, Gray, GrayFiles, Pinhole, StitchOptions};
use clap::{Subcommand, ValueEnum};

#[derive(Subcommand)]
pub enum PanoramaCommand {
    /// Stitch the images of a camera turning about its centre into a panorama (360 degrees when the last image overlaps the first); its geometry is written beside it as JSON.
    ///
    /// Example: cataglyph panorama stitch views/view_*.png --focal 554.3 --out pano.png --features pano-features.json
    #[command(allow_negative_numbers = true)]
    Stitch {
        /// The images, in the order taken.
        #[arg(required = true)]
        images: Vec<PathBuf>,
        /// Focal length of the camera, pixels.
        #[arg(long)]
        focal: f64,
        /// Principal point X,Y in pixels (default: the image centre).
        #[arg(long, value_parser = parse_pair, allow_hyphen_values = true)]
        principal_point: Option<(f64, f64)>,
        /// Pan angles from the pan-tilt unit, degrees counter-clockwise, one per image: the starting guess of the registration.
        #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
        pans: Option<Vec<f64>>,
        /// Where to write the panorama (PNG); the geometry goes beside it as .json.
        #[arg(long)]
        out: PathBuf,
        /// Also write the features of the original images, mapped to bearings, as JSON.
        #[arg(long)]
        features: Option<PathBuf>,
        /// Detector of those features.
        #[arg(long, value_enum, default_value_t = Detector::Mser)]
        detector: Detector,
        /// Register by correlation only (no features).
        #[arg(long)]
        correlation_only: bool,
        /// Blend the views as taken, without evening out their gains first
        /// (a camera whose gain changed between views shows vertical bands).
        #[arg(long)]
        no_gain_compensation: bool,
        /// Print the result as JSON on standard output.
        #[arg(long)]
        json: bool,
    },
    /// Unwrap the ring of a mirror (catadioptric) image into a panorama strip; its geometry is written beside it as JSON.
    ///
    /// Example: cataglyph panorama unwrap mirror.png --center 199.5,199.5 --radii 32,192 --horizon 117 --out pano.png
    #[command(allow_negative_numbers = true)]
    Unwrap {
        /// The mirror image.
        image: PathBuf,
        /// Centre of the mirror X,Y, pixels.
        #[arg(long, value_parser = parse_pair, allow_hyphen_values = true)]
        center: (f64, f64),
        /// Inner and outer radius of the useful ring R_IN,R_OUT, pixels.
        #[arg(long, value_parser = parse_pair, allow_hyphen_values = true)]
        radii: (f64, f64),
        /// Radius of the horizon (zero elevation), pixels.
        #[arg(long)]
        horizon: f64,
        /// Elevations at the inner and outer radius IN,OUT in degrees, where the mirror's are known (default: square pixels at the horizon).
        #[arg(long, value_parser = parse_pair, allow_hyphen_values = true)]
        elevations: Option<(f64, f64)>,
        /// Where to write the strip (PNG); the geometry goes beside it as .json.
        #[arg(long)]
        out: PathBuf,
        /// Print the result as JSON on standard output.
        #[arg(long)]
        json: bool,
    },
}

#[derive(Clone, Copy, ValueEnum)]
pub enum Detector {
    Mser,
    Dog,
}

fn parse_pair(s: &str) -> Result<(f64, f64), String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|p| p.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|_| format!("'{s}' is not two numbers A,B"))?;
    match v[..] {
        [a, b] if a.is_finite() && b.is_finite() => Ok((a, b)),
        _ => Err(format!("'{s}' is not two numbers A,B")),
    }
}

/// Files to put in place together: every one written under a temporary name
/// first, renamed only when all are written.
struct Outputs(Vec<(PathBuf, Vec<u8>)>);

impl Outputs {
    fn commit(self) -> Result<()> {
        let mut written = Vec::new();
        for (path, bytes) in &self.0 {
            let tmp = temp_name(path);
            if let Err(e) = std::fs::write(&tmp, bytes) {
                for t in written {
                    let _ = std::fs::remove_file(t);
                }
                let _ = std::fs::remove_file(&tmp);
                return Err(e).with_context(|| format!("writing {}", path.display()));
            }
            written.push(tmp);
        }
        for ((path, _), tmp) in self.0.iter().zip(&written) {
            std::fs::rename(tmp, path).with_context(|| format!("writing {}", path.display()))?;
        }
        Ok(())
    }
}

fn geometry_path(out: &Path) -> PathBuf {
    out.with_extension("json")
}

fn check_out(out: &Path) -> Result<()> {
    if out
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .as_deref()
        != Some("png")
    {
        bail!("--out must name a .png file, got {}", out.display());
    }
    if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
        if !dir.is_dir() {
            bail!("the folder of --out does not exist: {}", dir.display());
        }
    }
    Ok(())
}

pub fn run(cmd: PanoramaCommand) -> Result<()> {
    match cmd {
        PanoramaCommand::Stitch {
            images,
            focal,
            principal_point,
            pans,
            out,
            features,
            detector,
            correlation_only,
            no_gain_compensation,
            json,
        } => {
            check_out(&out)?;
            let imgs: Vec<Gray> = images
                .iter()
                .map(|p| Gray::load(p))
                .collect::<Result<_, _>>()?;
            let (w, h) = (imgs[0].width(), imgs[0].height());
            let cam = match principal_point {
                Some((cx, cy)) => Pinhole::with_principal_point(w, h, focal, cx, cy)?,
                None => Pinhole::new(w, h, focal)?,
            };
            let pans: Option<Vec<f64>> = pans.map(|p| p.iter().map(|d| d.to_radians()).collect());
            let opts = StitchOptions {
                use_features: !correlation_only,
                gain: if no_gain_compensation {
                    GainOptions::off()
                } else {
                    GainOptions::default()
                },
                ..StitchOptions::default()
            };
            eprintln!("stitching {} images", imgs.len());
            let pano = stitch(&imgs, &cam, pans.as_deref(), &opts)?;
            let names: Vec<String> = images.iter().map(|p| p.display().to_string()).collect();
            let info = pano.info(&names);
            let mut outputs = vec![
                (out.clone(), pano.image.encode_png()?),
                (geometry_path(&out), serde_json::to_vec_pretty(&info)?),
            ];
            if let Some(fpath) = &features {
                let kind = match detector {
                    Detector::Mser => DetectorKind::Mser,
                    Detector::Dog => DetectorKind::Dog,
                };
                let feats = sweep_features(&imgs, &pano.registration, &Extractor::new(kind))?;
                outputs.push((fpath.clone(), serde_json::to_vec(&feats)?));
            }
            Outputs(outputs).commit()?;
            let reg = &pano.registration;
            let cov = pano.coverage();
            if json {
                let v = serde_json::json!({
                    "width": reg.width,
                    "rows": pano.image.height(),
                    "focal": cam.fx,
                    "images": info["images"],
                    "coverage_deg": cov.coverage_deg,
                    "missing_deg": cov.missing_deg,
                    "closed": reg.closed,
                    "loop_error": reg.loop_error,
                    "links": reg.links,
                });
                println!("{}", serde_json::to_string_pretty(&v)?);
            } else {
                println!(
                    "{} x {} panorama, {:.2} degrees covered{}",
                    reg.width,
                    pano.image.height(),
                    cov.coverage_deg,
                    match reg.loop_error {
                        Some(e) =>
                            format!(", loop closed (measured turn off by {:.3} %)", 100.0 * e),
                        None => ", partial sweep".into(),
                    }
                );
                for (name, p) in names.iter().zip(&reg.pans) {
                    println!("  {:9.3} deg  {name}", p.to_degrees());
                }
            }
            eprintln!(
                "wrote {} and {}",
                out.display(),
                geometry_path(&out).display()
            );
            Ok(())
        }
        PanoramaCommand::Unwrap {
            image,
            center,
            radii,
            horizon,
            elevations,
            out,
            json,
        } => {
            check_out(&out)?;
            let img = Gray::load(&image)?;
            let size = (img.width(), img.height());
            let mirror = match elevations {
                Some(el) => ImageGeometry::mirror(size, center, radii, el)?,
                None => ImageGeometry::mirror_with_horizon(size, center, radii, horizon)?,
            };
            let (strip, geometry) = unwrap(&img, &mirror)?;
            let info = cataglyph_core::dataset::DatasetInfo {
                geometry: geometry.clone(),
                source: Some(cataglyph_core::dataset::ImageSource::Other(format!(
                    "unwrapped from the mirror image {}",
                    image.display()
                ))),
            };
            Outputs(vec![
                (out.clone(), strip.encode_png()?),
                (geometry_path(&out), serde_json::to_vec_pretty(&info)?),
            ])
            .commit()?;
            if json {
                let v = serde_json::json!({
                    "width": strip.width(),
                    "rows": strip.height(),
                    // Pixels per radian along a row at the horizon.
                    "focal": f64::from(strip.width()) / std::f64::consts::TAU,
                    "images": [{ "file": image.display().to_string(), "pan_deg": 0.0 }],
                    "coverage_deg": 360.0,
                    "geometry": geometry,
                });
                println!("{}", serde_json::to_string_pretty(&v)?);
            } else {
                println!("{} x {} strip", strip.width(), strip.height());
            }
            eprintln!(
                "wrote {} and {}",
                out.display(),
                geometry_path(&out).display()
            );
            Ok(())
        }
    }
}
