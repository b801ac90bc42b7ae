//! Camera capture through OpenCV's `VideoCapture`: a device index, a video
//! file or image sequence, or a GStreamer pipeline; with a timeout on opening
//! and on every frame, and fixed exposure and gain where the device takes them
//! (the paper notes that automatic gain changes between the images of a sweep).
//!
//! `VideoCapture` blocks, so it lives on a thread of its own; the async side
//! waits for it with a timeout and never blocks the runtime.

use std::path::PathBuf;
use std::sync::mpsc;
use std::time::Duration;

use opencv::core::{Mat, MatTraitConst, CV_8U};
use opencv::prelude::*;
use opencv::{imgproc, videoio};
use tokio::sync::oneshot;

use crate::error::{Result, RobotError};
use cataglyph_robot_api::{BoxFuture, Camera, DeviceResult, Frame};

/// Where frames come from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum CameraSource {
    /// A capture device by index (`/dev/video<N>`).
    Device(i32),
    /// A video file, or an image sequence such as `frames/img_%03d.png`.
    File(PathBuf),
    /// A GStreamer pipeline ending in `appsink`.
    Pipeline(String),
}

impl CameraSource {
    /// Reads a source: a whole number is a device, a string with `!` a
    /// GStreamer pipeline, anything else a file.
    pub fn parse(s: &str) -> CameraSource {
        let s = s.trim();
        if let Ok(n) = s.parse::<i32>() {
            CameraSource::Device(n)
        } else if s.contains('!') {
            CameraSource::Pipeline(s.to_string())
        } else {
            CameraSource::File(PathBuf::from(s))
        }
    }
}

/// How to set the camera up.
#[derive(Debug, Clone)]
pub struct CameraConfig {
    /// Longest wait for opening and for each frame.
    pub timeout: Duration,
    /// Fixed exposure (device units; for V4L2 in units of 100 us); `None` leaves it.
    pub exposure: Option<f64>,
    /// Fixed gain (device units); `None` leaves it.
    pub gain: Option<f64>,
}

impl Default for CameraConfig {
    fn default() -> Self {
        CameraConfig {
            timeout: Duration::from_secs(5),
            exposure: None,
            gain: None,
        }
    }
}

/// Which of the requested settings the device took.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct SettingReport {
    /// The setting.
    pub name: &'static str,
    /// The value asked for.
    pub value: f64,
    /// Whether the device accepted it.
    pub accepted: bool,
}

type FrameReply = oneshot::Sender<Result<Frame>>;

/// A camera read through OpenCV.
pub struct OpenCvCamera {
    requests: mpsc::Sender<FrameReply>,
    timeout: Duration,
    settings: Vec<SettingReport>,
    sequence: u64,
}

fn cv(e: opencv::Error) -> RobotError {
    RobotError::Camera(e.to_string())
}

fn open_capture(source: &CameraSource) -> Result<videoio::VideoCapture> {
    let cap = match source {
        CameraSource::Device(n) => videoio::VideoCapture::new(*n, videoio::CAP_ANY),
        CameraSource::File(p) => {
            if !p.to_string_lossy().contains('%') && !p.exists() {
                return Err(RobotError::Camera(format!("{}: no such file", p.display())));
            }
            videoio::VideoCapture::from_file(p, videoio::CAP_ANY)
        }
        CameraSource::Pipeline(s) => videoio::VideoCapture::from_file(s, videoio::CAP_GSTREAMER),
    }
    .map_err(cv)?;
    if !cap.is_opened().map_err(cv)? {
        return Err(RobotError::Camera(format!("cannot open {source:?}")));
    }
    Ok(cap)
}

fn apply_settings(cap: &mut videoio::VideoCapture, cfg: &CameraConfig) -> Vec<SettingReport> {
    let mut report = Vec::new();
    let mut set = |name, prop, value| {
        let accepted = cap.set(prop, value).unwrap_or(false);
        report.push(SettingReport {
            name,
            value,
            accepted,
        });
    };
    if let Some(e) = cfg.exposure {
        // V4L2 takes 1 for manual exposure (3 is automatic).
        set("auto_exposure", videoio::CAP_PROP_AUTO_EXPOSURE, 1.0);
        set("exposure", videoio::CAP_PROP_EXPOSURE, e);
    }
    if let Some(g) = cfg.gain {
        set("gain", videoio::CAP_PROP_GAIN, g);
    }
    report
}

/// The frame of a Mat: 8-bit, grey or BGR.
fn to_frame(mat: &Mat) -> Result<Frame> {
    let mut m8 = Mat::default();
    let src = if mat.depth() != CV_8U {
        mat.convert_to(&mut m8, CV_8U, 1.0, 0.0).map_err(cv)?;
        &m8
    } else {
        mat
    };
    let mut bgr = Mat::default();
    let img = match src.channels() {
        1 | 3 => src,
        4 => {
            imgproc::cvt_color_def(src, &mut bgr, imgproc::COLOR_BGRA2BGR).map_err(cv)?;
            &bgr
        }
        n => return Err(RobotError::Camera(format!("frames of {n} channels"))),
    };
    let data = if img.is_continuous() {
        img.data_bytes().map_err(cv)?.to_vec()
    } else {
        img.try_clone()
            .map_err(cv)?
            .data_bytes()
            .map_err(cv)?
            .to_vec()
    };
    Ok(Frame {
        width: img.cols() as u32,
        height: img.rows() as u32,
        channels: img.channels() as u8,
        data,
        sequence: 0,
    })
}

fn grab(cap: &mut videoio::VideoCapture) -> Result<Frame> {
    let mut mat = Mat::default();
    if !cap.read(&mut mat).map_err(cv)? || mat.empty() {
        return Err(RobotError::Camera(
            "no frame (end of the file, or the device is gone)".into(),
        ));
    }
    to_frame(&mat)
}

impl OpenCvCamera {
    /// Opens the source on a capture thread, within the configured timeout.
    pub async fn open(source: CameraSource, cfg: CameraConfig) -> Result<OpenCvCamera> {
        let (opened_tx, opened_rx) = oneshot::channel();
        let (requests, rx) = mpsc::channel::<FrameReply>();
        let worker_cfg = cfg.clone();
        let what = format!("{source:?}");
        std::thread::Builder::new()
            .name("camera".into())
            .spawn(move || {
                let mut cap = match open_capture(&source) {
                    Ok(c) => c,
                    Err(e) => {
                        let _ = opened_tx.send(Err(e));
                        return;
                    }
                };
                let _ = opened_tx.send(Ok(apply_settings(&mut cap, &worker_cfg)));
                // Ends when the camera is dropped and the channel closes.
                while let Ok(reply) = rx.recv() {
                    let _ = reply.send(grab(&mut cap));
                }
            })?;
        let settings = tokio::time::timeout(cfg.timeout, opened_rx)
            .await
            .map_err(|_| {
                RobotError::Timeout(format!(
                    "opening camera {what} took longer than {:.1} s",
                    cfg.timeout.as_secs_f64()
                ))
            })?
            .map_err(|_| RobotError::Camera("the capture thread ended".into()))??;
        Ok(OpenCvCamera {
            requests,
            timeout: cfg.timeout,
            settings,
            sequence: 0,
        })
    }

    /// Which of the requested exposure and gain settings the device took.
    pub fn settings(&self) -> &[SettingReport] {
        &self.settings
    }

    /// The next frame, within the timeout.
    pub async fn frame(&mut self) -> Result<Frame> {
        let (tx, rx) = oneshot::channel();
        self.requests
            .send(tx)
            .map_err(|_| RobotError::Camera("the capture thread ended".into()))?;
        let mut f = tokio::time::timeout(self.timeout, rx)
            .await
            .map_err(|_| {
                RobotError::Timeout(format!(
                    "no frame within {:.1} s",
                    self.timeout.as_secs_f64()
                ))
            })?
            .map_err(|_| RobotError::Camera("the capture thread ended".into()))??;
        f.sequence = self.sequence;
        self.sequence += 1;
        Ok(f)
    }
}

impl Camera for OpenCvCamera {
    fn capture(&mut self) -> BoxFuture<'_, DeviceResult<Frame>> {
        Box::pin(async move { Ok(self.frame().await?) })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sources_parse() {
        assert_eq!(CameraSource::parse("0"), CameraSource::Device(0));
        assert_eq!(
            CameraSource::parse("v4l2src ! videoconvert ! appsink"),
            CameraSource::Pipeline("v4l2src ! videoconvert ! appsink".into())
        );
        assert_eq!(
            CameraSource::parse("run/img_%03d.png"),
            CameraSource::File("run/img_%03d.png".into())
        );
    }
}
