//! Panoramas from a camera on a pan-tilt unit (Section 2.1): the sweep of the
//! robot crate, registered by the panorama crate, features taken from the
//! original images and mapped to bearings on the cylinder.

use std::sync::Arc;

use cataglyph_core::angle::wrap_two_pi;
use cataglyph_core::geometry::{Columns, ImageGeometry};
use cataglyph_core::{Bearing, Feature, Strip, StripSpec};
use cataglyph_features::Extractor;
use cataglyph_panorama::blend::compose;
use cataglyph_panorama::features::sweep_features;
use cataglyph_panorama::stitch::register_sequence;
use cataglyph_panorama::{Gray, Pinhole, StitchOptions};
use cataglyph_robot_api::acquisition::{sweep, SweepPlan};
use cataglyph_robot_api::{BoxFuture, Camera, MobileBase, PanTilt};

use crate::source::{frame_to_gray, Panorama};
use crate::{ConfigProblem, NavError, Observation, PanoramaSource};

/// A pan-tilt camera as a panorama source.
pub struct SweepSource {
    ptu: Box<dyn PanTilt>,
    camera: Box<dyn Camera>,
    base: Option<Arc<dyn MobileBase>>,
    plan: SweepPlan,
    pinhole: Pinhole,
    stitch: StitchOptions,
    extractor: Extractor,
    strip: Option<StripSpec>,
}

impl SweepSource {
    /// Sweeps `ptu` with `camera` (intrinsics `pinhole`) by `plan`, turning
    /// `base` for the views the unit cannot reach; features by `extractor`.
    pub fn new(
        ptu: Box<dyn PanTilt>,
        camera: Box<dyn Camera>,
        base: Option<Arc<dyn MobileBase>>,
        plan: SweepPlan,
        pinhole: Pinhole,
        extractor: Extractor,
    ) -> Self {
        Self {
            ptu,
            camera,
            base,
            plan,
            pinhole,
            stitch: StitchOptions::default(),
            extractor,
            strip: None,
        }
    }

    /// The same source making each panorama's strip of shape `spec` too
    /// (the map's: [`crate::MapCamera::strip`]), from the stitched cylinder.
    pub fn with_strip(mut self, spec: Option<StripSpec>) -> Self {
        self.strip = spec;
        self
    }
}

/// The views of one sweep, grey, in the order of their azimuths from the
/// first view, with those azimuths (the registration's guess).
struct Views {
    images: Vec<Gray>,
    pans: Vec<f64>,
    /// Azimuth of the first view in the robot's frame.
    first: f64,
}

impl SweepSource {
    /// Sweeps round and sorts the views by azimuth from the first.
    async fn views(&mut self) -> Result<Views, NavError> {
        let taken = sweep(
            self.ptu.as_mut(),
            self.camera.as_mut(),
            self.base.as_deref(),
            &self.plan,
        )
        .await?;
        let first = taken.frames.first().ok_or(ConfigProblem::NoView)?.azimuth;
        // The stitcher registers each image with the next around the turn;
        // the sweep takes them in the order the unit and the robot reach them.
        let mut frames: Vec<_> = taken
            .frames
            .iter()
            .map(|f| (wrap_two_pi(f.azimuth - first), f))
            .collect();
        frames.sort_by(|a, b| a.0.total_cmp(&b.0));
        let images = frames
            .iter()
            .map(|(_, f)| frame_to_gray(&f.frame))
            .collect::<Result<_, NavError>>()?;
        Ok(Views {
            images,
            pans: frames.iter().map(|(p, _)| *p).collect(),
            first,
        })
    }
}

/// The cylindrical panorama `width` columns wide (square pixels: its focal is
/// `width / 2 pi`) that a sweep of views of `pinhole` at tilt 0 fills: the
/// rows within 90 % of the views' half height about the horizon, which
/// every column has from some view when views overlap by a third.
pub fn sweep_geometry(pinhole: &Pinhole, width: u32) -> ImageGeometry {
    let focal = f64::from(width) / std::f64::consts::TAU;
    let half = pinhole.cy.min(f64::from(pinhole.height) - 1.0 - pinhole.cy) / pinhole.fy;
    let rows = (2.0 * (0.9 * focal * half).floor()).max(2.0) as u32;
    ImageGeometry::Cylindrical {
        width,
        rows,
        focal,
        horizon_row: (f64::from(rows) - 1.0) / 2.0,
        columns: Columns::Clockwise,
    }
}

/// Columns of a recorded sweep panorama: the rendered maps' width.
pub const SWEEP_PANORAMA_WIDTH: u32 = 1440;

impl PanoramaSource for SweepSource {
    fn image(&mut self) -> BoxFuture<'_, Result<Gray, NavError>> {
        Box::pin(async move {
            let views = self.views().await?;
            let (pinhole, stitch, to) = (self.pinhole, self.stitch, self.geometry());
            tokio::task::spawn_blocking(move || {
                let registration =
                    register_sequence(&views.images, &pinhole, Some(&views.pans), &stitch)?;
                let pano = compose(&views.images, registration, stitch.blend)?;
                // The stitched cylinder starts at the first view: turned
                // into the robot's frame.
                Ok::<_, NavError>(
                    pano.geometry
                        .reproject(&pano.image, &to, views.first)
                        .map_err(cataglyph_panorama::PanoramaError::from)?,
                )
            })
            .await
            .map_err(|e| NavError::Panicked {
                task: "stitching",
                message: e.to_string(),
            })?
        })
    }

    fn geometry(&self) -> ImageGeometry {
        sweep_geometry(&self.pinhole, SWEEP_PANORAMA_WIDTH)
    }

    fn acquire(&mut self, describe: bool) -> BoxFuture<'_, Result<Observation, NavError>> {
        Box::pin(async move {
            let Views {
                images,
                pans,
                first,
            } = self.views().await?;
            let extractor = Extractor {
                descriptors: describe,
                ..self.extractor
            };
            let (pinhole, stitch, spec) = (self.pinhole, self.stitch, self.strip);
            let (features, strip, panorama) = tokio::task::spawn_blocking(move || {
                let registration = register_sequence(&images, &pinhole, Some(&pans), &stitch)?;
                let features = sweep_features(&images, &registration, &extractor)?;
                // The stitched cylinder starts at the first view: its strip
                // is turned into the robot's frame, and so are the bearings
                // drawn on it.
                let pano = compose(&images, registration, stitch.blend)?;
                let strip = spec
                    .map(|spec| Strip::of_turned_image(&pano.image, &pano.geometry, spec, first))
                    .transpose()?;
                let panorama = Panorama {
                    image: pano.image,
                    geometry: pano.geometry,
                    turn: first,
                };
                Ok::<_, NavError>((features, strip, panorama))
            })
            .await
            .map_err(|e| NavError::Panicked {
                task: "stitching",
                message: e.to_string(),
            })??;
            // Bearings on the panorama run from the first view: into the robot's frame.
            let features = features
                .into_iter()
                .map(|f| Feature {
                    bearing: Bearing::new(f.bearing.azimuth + first, f.bearing.elevation),
                    ..f
                })
                .collect();
            Ok(Observation {
                features,
                strip,
                panorama: Some(Arc::new(panorama)),
            })
        })
    }
}
