//! Camera capture from files OpenCV writes here: an image sequence and an
//! MJPEG video, made in a temporary folder by the test itself.
#![cfg(feature = "camera")]

use std::path::PathBuf;
use std::time::{Duration, Instant};

use cataglyph_robot::camera::{CameraConfig, CameraSource, OpenCvCamera};
use cataglyph_robot::{Camera, DeviceError, RobotError};
use opencv::core::{Mat, Scalar, Size, Vector, CV_8UC3};
use opencv::prelude::*;
use opencv::{imgcodecs, videoio};

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("cataglyph-camera-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn grey(level: f64) -> Mat {
    Mat::new_rows_cols_with_default(48, 64, CV_8UC3, Scalar::all(level)).unwrap()
}

#[tokio::test]
async fn an_image_sequence_gives_its_frames_then_a_clear_end() {
    let dir = temp_dir("seq");
    for k in 0..5 {
        let path = dir.join(format!("img_{k:03}.png"));
        imgcodecs::imwrite(
            path.to_str().unwrap(),
            &grey(40.0 * k as f64),
            &Vector::new(),
        )
        .unwrap();
    }
    let cfg = CameraConfig {
        exposure: Some(100.0),
        gain: Some(4.0),
        ..CameraConfig::default()
    };
    let mut cam = OpenCvCamera::open(CameraSource::File(dir.join("img_%03d.png")), cfg)
        .await
        .unwrap();
    // Files take no exposure or gain: reported, not pretended.
    assert_eq!(cam.settings().len(), 3);
    assert!(cam.settings().iter().all(|s| !s.accepted));
    for k in 0..5u64 {
        let f = cam.capture().await.unwrap();
        assert_eq!((f.width, f.height, f.channels, f.sequence), (64, 48, 3, k));
        assert_eq!(f.at(10, 10, 1), Some(40 * k as u8));
        assert_eq!(f.data.len(), 64 * 48 * 3);
    }
    let e = cam.capture().await.err().unwrap();
    assert!(matches!(e, DeviceError::Camera(_)), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[tokio::test]
async fn a_video_file_plays_back() {
    let dir = temp_dir("avi");
    let path = dir.join("clip.avi");
    let fourcc = videoio::VideoWriter::fourcc('M', 'J', 'P', 'G').unwrap();
    let mut w = videoio::VideoWriter::new(
        path.to_str().unwrap(),
        fourcc,
        10.0,
        Size::new(64, 48),
        true,
    )
    .unwrap();
    assert!(w.is_opened().unwrap(), "this OpenCV writes MJPEG AVI");
    for k in 0..8 {
        w.write(&grey(20.0 + 25.0 * k as f64)).unwrap();
    }
    w.release().unwrap();
    let mut cam = OpenCvCamera::open(CameraSource::File(path), CameraConfig::default())
        .await
        .unwrap();
    for k in 0..8 {
        let f = cam.capture().await.unwrap();
        let v = f.at(32, 24, 0).unwrap() as f64;
        assert!((v - (20.0 + 25.0 * k as f64)).abs() < 6.0, "frame {k}: {v}");
    }
    assert!(cam.capture().await.is_err());
    let _ = std::fs::remove_dir_all(&dir);
}

#[tokio::test]
async fn a_missing_file_is_a_clear_error() {
    let e = OpenCvCamera::open(
        CameraSource::File("/nonexistent/cataglyph.avi".into()),
        CameraConfig::default(),
    )
    .await
    .err()
    .unwrap();
    assert!(e.to_string().contains("no such file"), "{e}");
}

#[tokio::test]
async fn a_source_that_blocks_times_out() {
    // A FIFO without a writer blocks whoever opens it to read.
    let dir = temp_dir("fifo");
    let fifo = dir.join("stuck.avi");
    nix::unistd::mkfifo(&fifo, nix::sys::stat::Mode::S_IRWXU).unwrap();
    let cfg = CameraConfig {
        timeout: Duration::from_millis(800),
        ..CameraConfig::default()
    };
    let t = Instant::now();
    let e = OpenCvCamera::open(CameraSource::File(fifo.clone()), cfg)
        .await
        .err()
        .unwrap();
    assert!(matches!(e, RobotError::Timeout(_)), "{e}");
    assert!(t.elapsed() < Duration::from_secs(5));
    // Let the stuck capture thread go: a writer that closes at once.
    let _ = std::fs::OpenOptions::new().write(true).open(&fifo);
    let _ = std::fs::remove_dir_all(&dir);
}
