//! Panoramas from a camera on a pan-tilt unit (Section 2.1): the sweep of the
//! robot crate, registered by the panorama crate, features taken from the
//! original images and mapped to bearings on the cylinder.

use std::sync::Arc;

use cataglyph_core::angle::wrap_two_pi;
use cataglyph_core::{Bearing, Feature, Strip, StripSpec};
use cataglyph_features::Extractor;
use cataglyph_panorama::blend::compose;
use cataglyph_panorama::features::sweep_features;
use cataglyph_panorama::stitch::register_sequence;
use cataglyph_panorama::{Gray, Pinhole, StitchOptions};
use cataglyph_robot_api::acquisition::{sweep, SweepPlan};
use cataglyph_robot_api::{BoxFuture, Camera, MobileBase, PanTilt};

use crate::source::frame_to_gray;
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

impl PanoramaSource for SweepSource {
    fn acquire(&mut self, describe: bool) -> BoxFuture<'_, Result<Observation, NavError>> {
        Box::pin(async move {
            let taken = sweep(
                self.ptu.as_mut(),
                self.camera.as_mut(),
                self.base.as_deref(),
                &self.plan,
            )
            .await?;
            let first = taken.frames.first().ok_or(ConfigProblem::NoView)?.azimuth;
            // The stitcher registers each image with the next around the
            // turn; the sweep takes them in the order the unit and the robot
            // reach them. Sorted by azimuth from the first view:
            let mut frames: Vec<_> = taken
                .frames
                .iter()
                .map(|f| (wrap_two_pi(f.azimuth - first), f))
                .collect();
            frames.sort_by(|a, b| a.0.total_cmp(&b.0));
            let images: Vec<Gray> = frames
                .iter()
                .map(|(_, f)| frame_to_gray(&f.frame))
                .collect::<Result<_, NavError>>()?;
            // The pans relative to the first view are the registration's guess.
            let pans: Vec<f64> = frames.iter().map(|(p, _)| *p).collect();
            let extractor = Extractor {
                descriptors: describe,
                ..self.extractor
            };
            let (pinhole, stitch, spec) = (self.pinhole, self.stitch, self.strip);
            let (features, strip) = tokio::task::spawn_blocking(move || {
                let registration = register_sequence(&images, &pinhole, Some(&pans), &stitch)?;
                let features = sweep_features(&images, &registration, &extractor)?;
                // The strip of the stitched cylinder, which starts at the
                // first view: turned into the robot's frame.
                let strip = match spec {
                    Some(spec) => {
                        let pano = compose(&images, registration, stitch.blend)?;
                        Some(Strip::of_turned_image(
                            &pano.image,
                            &pano.geometry,
                            spec,
                            first,
                        )?)
                    }
                    None => None,
                };
                Ok::<_, NavError>((features, strip))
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
            Ok(Observation { features, strip })
        })
    }
}
