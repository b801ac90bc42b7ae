//! Where the loop's panoramas come from: a camera that sees all around (a
//! rendered or a mirror camera), or a pan-tilt sweep (in [`crate::sweep`]).
//! Either way the loop receives the features of one panorama, as bearings in
//! the robot's frame (azimuth 0 = the robot's forward axis).

use cataglyph_core::geometry::ImageGeometry;
use cataglyph_core::Feature;
use cataglyph_features::{Extractor, GrayImage};
use cataglyph_robot::traits::{BoxFuture, Camera, Frame};

use crate::NavError;

/// The features of one panorama.
#[derive(Debug, Clone, PartialEq)]
pub struct Observation {
    /// Bearings in the robot's frame, with descriptors when they were asked for.
    pub features: Vec<Feature>,
}

/// A source of panoramas for the navigation loop.
pub trait PanoramaSource: Send {
    /// Takes a panorama where the robot stands and extracts its features;
    /// `describe` asks for SIFT descriptors (localisation needs them, homing
    /// does not). A frame without content is [`NavError::Blind`].
    fn acquire(&mut self, describe: bool) -> BoxFuture<'_, Result<Observation, NavError>>;
}

/// Frames whose pixel values all lie within this many grey levels of each
/// other carry no image: a covered lens, a dead sensor, a lamp off.
pub const BLANK_CONTRAST: u8 = 8;

/// A grey image of a camera frame (BGR frames converted with the ITU-R 601
/// weights); a frame without content is [`NavError::Blind`].
pub fn frame_to_gray(frame: &Frame) -> Result<GrayImage, NavError> {
    let pixels = frame.width as usize * frame.height as usize;
    if frame.data.len() != pixels * frame.channels as usize || pixels == 0 {
        return Err(NavError::Blind(format!(
            "frame {} is {}x{}x{} with {} bytes",
            frame.sequence,
            frame.width,
            frame.height,
            frame.channels,
            frame.data.len()
        )));
    }
    let grey: Vec<u8> = match frame.channels {
        1 => frame.data.clone(),
        3 => frame
            .data
            .chunks_exact(3)
            .map(|p| {
                let v = 0.114 * f64::from(p[0]) + 0.587 * f64::from(p[1]) + 0.299 * f64::from(p[2]);
                v.round() as u8
            })
            .collect(),
        c => {
            return Err(NavError::Blind(format!(
                "frame {} has {c} channels; 1 or 3 expected",
                frame.sequence
            )))
        }
    };
    let (lo, hi) = grey
        .iter()
        .fold((u8::MAX, u8::MIN), |(lo, hi), &v| (lo.min(v), hi.max(v)));
    if hi - lo < BLANK_CONTRAST {
        return Err(NavError::Blind(format!(
            "frame {} is blank (every pixel between {lo} and {hi})",
            frame.sequence
        )));
    }
    Ok(GrayImage::from_raw(frame.width, frame.height, &grey)?)
}

/// A camera whose every frame is a whole panorama of known geometry, column 0
/// (or the mirror's reference direction) on the robot's forward axis.
pub struct PanoramicCamera {
    camera: Box<dyn Camera>,
    geometry: ImageGeometry,
    extractor: Extractor,
}

impl PanoramicCamera {
    /// `camera` seen through `geometry`, features by `extractor` (its
    /// `descriptors` flag is set per acquisition).
    pub fn new(camera: Box<dyn Camera>, geometry: ImageGeometry, extractor: Extractor) -> Self {
        Self {
            camera,
            geometry,
            extractor,
        }
    }
}

impl PanoramaSource for PanoramicCamera {
    fn acquire(&mut self, describe: bool) -> BoxFuture<'_, Result<Observation, NavError>> {
        Box::pin(async move {
            let frame = self.camera.capture().await?;
            let image = frame_to_gray(&frame)?;
            let extractor = Extractor {
                descriptors: describe,
                ..self.extractor
            };
            // Detection is seconds of CPU on a large panorama: off the runtime's
            // worker so that the robot's link keeps being served.
            let geometry = self.geometry.clone();
            let features =
                tokio::task::spawn_blocking(move || extractor.features(&image, &geometry))
                    .await
                    .map_err(|e| NavError::Config(format!("feature extraction panicked: {e}")))??;
            Ok(Observation { features })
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
        assert_eq!(g.to_raw().unwrap()[..3], [0, 76, 255]);
    }
}
