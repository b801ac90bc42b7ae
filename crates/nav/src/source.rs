//! Where the loop's panoramas come from: a camera that sees all around (a
//! rendered or a mirror camera), or a pan-tilt sweep (in [`crate::sweep`]).
//! Either way the loop receives the features of one panorama, as bearings in
//! the robot's frame (azimuth 0 = the robot's forward axis).

use cataglyph_core::geometry::ImageGeometry;
use std::sync::Arc;

use cataglyph_core::{Bearing, Feature, Gray, Strip, StripSampler, StripSpec};
use cataglyph_features::Extractor;
use cataglyph_robot_api::{BoxFuture, Camera, Frame};

use crate::{BlindFrame, NavError};

/// The features of one panorama.
#[derive(Debug, Clone, PartialEq)]
pub struct Observation {
    /// Bearings in the robot's frame, with descriptors when they were asked for.
    pub features: Vec<Feature>,
    /// The panorama's strip in the robot's frame, when the source was given
    /// the map's strip shape (for the image-difference compass).
    pub strip: Option<Strip>,
    /// The panorama the features came from, for whoever watches the run (a
    /// log, a live viewer); `None` from a source that keeps no image.
    pub panorama: Option<Arc<Panorama>>,
}

/// A panorama as the source took it.
#[derive(Debug, Clone, PartialEq)]
pub struct Panorama {
    /// The image, grey.
    pub image: Gray,
    /// Its geometry.
    pub geometry: ImageGeometry,
    /// The azimuth in the robot's frame of the geometry's azimuth 0, radians
    /// (a sweep's cylinder starts at its first view; 0 for a camera that
    /// sees all around).
    pub turn: f64,
}

impl Panorama {
    /// Where the bearing `b` (robot's frame) is on the image, pixels.
    pub fn pixel(&self, b: &Bearing) -> Option<(f64, f64)> {
        self.geometry
            .bearing_to_pixel(&Bearing::new(b.azimuth - self.turn, b.elevation))
    }
}

/// A source of panoramas for the navigation loop.
pub trait PanoramaSource: Send {
    /// Takes a panorama where the robot stands and extracts its features;
    /// `describe` asks for SIFT descriptors (localisation needs them, homing
    /// does not). A frame without content is [`NavError::Blind`].
    fn acquire(&mut self, describe: bool) -> BoxFuture<'_, Result<Observation, NavError>>;

    /// Takes a panorama where the robot stands as an image (grey), seen
    /// through [`PanoramaSource::geometry`] with azimuth 0 on the robot's
    /// forward axis: what a recorded data set stores.
    fn image(&mut self) -> BoxFuture<'_, Result<Gray, NavError>>;

    /// The geometry of [`PanoramaSource::image`]'s panoramas.
    fn geometry(&self) -> ImageGeometry;
}

/// Frames whose pixel values all lie within this many grey levels of each
/// other carry no image: a covered lens, a dead sensor, a lamp off.
pub const BLANK_CONTRAST: u8 = 8;

/// A grey image of a camera frame (colour converted by the core's one
/// conversion, [`cataglyph_core::image::bgr_to_grey`]); a frame without
/// content is [`NavError::Blind`].
pub fn frame_to_gray(frame: &Frame) -> Result<Gray, NavError> {
    if !matches!(frame.channels, 1 | 3 | 4) {
        return Err(BlindFrame::Channels {
            sequence: frame.sequence,
            channels: frame.channels,
        }
        .into());
    }
    // With a valid channel count, what remains to refuse is a byte count
    // that is not the frame's size, or no pixels.
    let grey = Gray::from_interleaved(frame.width, frame.height, frame.channels, &frame.data)
        .map_err(|_| BlindFrame::Malformed {
            sequence: frame.sequence,
            width: frame.width,
            height: frame.height,
            channels: frame.channels,
            bytes: frame.data.len(),
        })?;
    let (lo, hi) = grey.range();
    if hi - lo < BLANK_CONTRAST {
        return Err(BlindFrame::Blank {
            sequence: frame.sequence,
            lo,
            hi,
        }
        .into());
    }
    Ok(grey)
}

/// A camera whose every frame is a whole panorama of known geometry, column 0
/// (or the mirror's reference direction) on the robot's forward axis.
pub struct PanoramicCamera {
    camera: Box<dyn Camera>,
    geometry: ImageGeometry,
    extractor: Extractor,
    strip: Option<StripSpec>,
    /// Made on the first panorama with a strip.
    sampler: Option<Arc<StripSampler>>,
}

impl PanoramicCamera {
    /// `camera` seen through `geometry`, features by `extractor` (its
    /// `descriptors` flag is set per acquisition).
    pub fn new(camera: Box<dyn Camera>, geometry: ImageGeometry, extractor: Extractor) -> Self {
        Self {
            camera,
            geometry,
            extractor,
            strip: None,
            sampler: None,
        }
    }

    /// The same camera making each panorama's strip of shape `spec` too
    /// (the map's: [`crate::MapCamera::strip`]).
    pub fn with_strip(mut self, spec: Option<StripSpec>) -> Self {
        self.strip = spec;
        self.sampler = None;
        self
    }
}

impl PanoramicCamera {
    /// The next frame as a grey panorama of the geometry's size.
    async fn panorama(&mut self) -> Result<Gray, NavError> {
        let frame = self.camera.capture().await?;
        let (w, h) = self.geometry.size();
        if (frame.width, frame.height) != (w, h) {
            return Err(BlindFrame::Size {
                sequence: frame.sequence,
                width: frame.width,
                height: frame.height,
                expected_width: w,
                expected_height: h,
            }
            .into());
        }
        frame_to_gray(&frame)
    }
}

impl PanoramaSource for PanoramicCamera {
    fn image(&mut self) -> BoxFuture<'_, Result<Gray, NavError>> {
        Box::pin(self.panorama())
    }

    fn geometry(&self) -> ImageGeometry {
        self.geometry.clone()
    }

    fn acquire(&mut self, describe: bool) -> BoxFuture<'_, Result<Observation, NavError>> {
        Box::pin(async move {
            let image = self.panorama().await?;
            let extractor = Extractor {
                descriptors: describe,
                ..self.extractor
            };
            // Detection is seconds of CPU on a large panorama: off the runtime's
            // worker so that the robot's link keeps being served.
            if let (Some(spec), None) = (self.strip, &self.sampler) {
                self.sampler = Some(Arc::new(StripSampler::new(&self.geometry, spec, 0.0)?));
            }
            let geometry = self.geometry.clone();
            let sampler = self.sampler.clone();
            let (features, strip, image) = tokio::task::spawn_blocking(move || {
                let strip: Option<Strip> = sampler.map(|s| s.strip(&image)).transpose()?;
                let features = extractor.features(&image, &geometry)?;
                Ok::<_, NavError>((features, strip, image))
            })
            .await
            .map_err(|e| NavError::Panicked {
                task: "feature extraction",
                message: e.to_string(),
            })??;
            Ok(Observation {
                features,
                strip,
                panorama: Some(Arc::new(Panorama {
                    image,
                    geometry: self.geometry.clone(),
                    turn: 0.0,
                })),
            })
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(channels: u8, data: Vec<u8>) -> Frame {
        Frame {
            width: 4,
            height: 2,
            channels,
            data,
            sequence: 7,
        }
    }

    #[test]
    fn blank_and_malformed_frames_are_blind() {
        for f in [
            frame(1, vec![0; 8]),
            frame(1, vec![200; 8]),
            frame(3, vec![3; 24]),
            frame(1, vec![0; 7]),
            frame(2, vec![0; 16]),
        ] {
            assert!(matches!(frame_to_gray(&f), Err(NavError::Blind(_))));
        }
    }

    #[test]
    fn colour_frames_turn_grey() {
        let mut data = vec![0u8; 24];
        // Pixel 1 pure red (BGR order), pixel 2 white.
        data[5] = 255;
        data[6..9].copy_from_slice(&[255, 255, 255]);
        let g = frame_to_gray(&frame(3, data)).unwrap();
        assert_eq!(g.pixels()[..3], [0, 76, 255]);
    }
}
