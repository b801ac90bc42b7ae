//! `cataglyph features`: the features of one image.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use cataglyph_core::dataset::INFO_FILE;
use cataglyph_core::geometry::ImageGeometry;
use cataglyph_features::{draw_regions, load_gray, DetectorKind, Extractor, Gray, Photometric};
use clap::Args;

/// The features of one image.
///
/// Example: cataglyph features --image pano.png --detector mser --json
#[derive(Args)]
pub struct FeaturesArgs {
    /// The image.
    #[arg(long)]
    image: PathBuf,
    /// Its geometry: a dataset.json (or a bare geometry). Default: the JSON of the
    /// same name beside the image, then the folder's dataset.json, else a
    /// full-turn cylindrical panorama with square pixels.
    #[arg(long)]
    geometry: Option<PathBuf>,
    /// mser or dog.
    #[arg(long, default_value = "mser")]
    detector: DetectorKind,
    /// The grey levels the detector sees: linear (the paper's), log or local
    /// (see `map build --photometric`).
    #[arg(long, default_value = "linear")]
    photometric: Photometric,
    /// Print JSON instead of a summary.
    #[arg(long)]
    json: bool,
    /// Include each feature's SIFT descriptor in the JSON.
    #[arg(long)]
    descriptors: bool,
    /// Draw the regions on the image into this PNG.
    #[arg(long)]
    draw: Option<PathBuf>,
}

/// A geometry from a `dataset.json` (`{"geometry": ...}`) or a bare geometry file.
pub fn read_geometry(path: &Path) -> Result<ImageGeometry> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let value: serde_json::Value =
        serde_json::from_str(&text).with_context(|| format!("{}: not JSON", path.display()))?;
    let g = value.get("geometry").cloned().unwrap_or(value);
    let g: ImageGeometry = serde_json::from_value(g)
        .with_context(|| format!("{}: not an image geometry", path.display()))?;
    g.validate().with_context(|| path.display().to_string())?;
    Ok(g)
}

fn geometry_for(args: &FeaturesArgs, img: &Gray) -> Result<(ImageGeometry, String)> {
    if let Some(p) = &args.geometry {
        return Ok((read_geometry(p)?, p.display().to_string()));
    }
    let beside = args.image.with_extension("json");
    let folder = args
        .image
        .parent()
        .unwrap_or(Path::new("."))
        .join(INFO_FILE);
    for candidate in [beside, folder] {
        if candidate.is_file() {
            return Ok((read_geometry(&candidate)?, candidate.display().to_string()));
        }
    }
    let (w, h) = (img.width(), img.height());
    let focal = f64::from(w) / std::f64::consts::TAU;
    let g = ImageGeometry::Cylindrical {
        width: w,
        rows: h,
        focal,
        horizon_row: (f64::from(h) - 1.0) / 2.0,
        columns: Default::default(),
    };
    Ok((
        g,
        "assumed: full-turn cylindrical panorama, square pixels".into(),
    ))
}

pub fn run(args: FeaturesArgs) -> Result<()> {
    let img = load_gray(&args.image)?;
    let (geometry, from) = geometry_for(&args, &img)?;
    let ex = Extractor {
        descriptors: args.descriptors,
        photometric: args.photometric,
        ..Extractor::new(args.detector)
    };
    let located = ex.located(&img, &geometry)?;
    if let Some(path) = &args.draw {
        let regions: Vec<_> = located.iter().map(|(r, _)| r.clone()).collect();
        draw_regions(&img, &regions, path)?;
        eprintln!("drew {} regions on {}", regions.len(), path.display());
    }
    if args.json {
        let features: Vec<_> = located
            .iter()
            .map(|(r, f)| {
                let mut v = serde_json::json!({
                    "x": r.x,
                    "y": r.y,
                    "area": r.area,
                    "azimuth_deg": f.bearing.azimuth.to_degrees(),
                    "elevation_deg": f.bearing.elevation.to_degrees(),
                    "scale_deg": f.scale.to_degrees(),
                });
                if let Some(d) = &f.descriptor {
                    v["descriptor"] = serde_json::json!(d.0);
                }
                v
            })
            .collect();
        let out = serde_json::json!({
            "image": args.image.display().to_string(),
            "detector": args.detector.name(),
            "geometry": geometry,
            "count": features.len(),
            "features": features,
        });
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        println!(
            "{}: {} {} features ({} x {}, geometry {})",
            args.image.display(),
            located.len(),
            args.detector,
            img.width(),
            img.height(),
            from
        );
    }
    Ok(())
}
