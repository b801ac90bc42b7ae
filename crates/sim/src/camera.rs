//! The simulated cameras: the panoramic camera (cylindrical, or under a
//! mirror) and the pinhole camera on a PTU-46, both rendering the textured world at the robot's true
//! pose, behind [`Camera`] and [`PanTilt`].
//!
//! Rendering runs on the calling thread (and rayon's pool) inside `capture`:
//! a simulation waits for its images as the robot waits for its camera.

use std::f64::consts::PI;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};

use cataglyph_core::geometry::ImageGeometry;
use cataglyph_core::{Gray, Pinhole, Pose2};
use cataglyph_robot_api::{BoxFuture, Camera, DeviceError, Frame, PanTilt, PanTiltLimits};

use super::{PoseSource, SimRobotError};
use cataglyph_render::{RenderError, Scene, Supersample};

/// The limits of a PTU-46: pan +-159 degrees, tilt -47 to +31 degrees.
pub const PTU46_LIMITS: PanTiltLimits = PanTiltLimits {
    pan_min: -159.0 * PI / 180.0,
    pan_max: 159.0 * PI / 180.0,
    tilt_min: -47.0 * PI / 180.0,
    tilt_max: 31.0 * PI / 180.0,
};

/// How far outside its limits (radians) a move is still taken, and clamped:
/// the sweep planner allows for rounding at the limits.
const LIMIT_SLACK: f64 = 1e-6;

/// A switch that makes a camera return all-black frames (the lights went
/// out, the lens is covered): clones share it, so a test can turn it on while
/// the navigation owns the camera.
#[derive(Debug, Clone, Default)]
pub struct BlackFrames(Arc<AtomicBool>);

impl BlackFrames {
    /// Turns black frames on or off.
    pub fn set(&self, on: bool) {
        self.0.store(on, Ordering::Relaxed);
    }

    /// Whether frames are black.
    pub fn is_on(&self) -> bool {
        self.0.load(Ordering::Relaxed)
    }
}

/// The panorama camera. The defaults are those of `cataglyph render grid`, so
/// that its panoramas match maps built from rendered grids.
#[derive(Debug, Clone, PartialEq)]
pub struct PanoramaCameraConfig {
    /// Columns, one full turn (1440).
    pub width: u32,
    /// Rows (360).
    pub rows: u32,
    /// Vertical field of view, radians, symmetric about the horizon (90 degrees).
    pub vfov: f64,
    /// Height of the camera above the floor, metres (1.0).
    pub camera_height: f64,
    /// Rays per pixel (2 x 2).
    pub supersample: Supersample,
    /// Start with black frames (see [`BlackFrames`]).
    pub black_frames: bool,
    /// Another lens than the cylinder of `width`, `rows` and `vfov`, which
    /// are then not used: any geometry the renderer takes, such as a camera
    /// under a mirror ([`ImageGeometry::Mirror`]), whose frames are ring
    /// images. `None` (the default): the cylinder.
    pub lens: Option<ImageGeometry>,
}

impl Default for PanoramaCameraConfig {
    fn default() -> Self {
        Self {
            width: 1440,
            rows: 360,
            vfov: 90f64.to_radians(),
            camera_height: 1.0,
            supersample: Supersample::DEFAULT,
            black_frames: false,
            lens: None,
        }
    }
}

impl PanoramaCameraConfig {
    /// The image geometry of its panoramas: `lens` if given, else
    /// cylindrical, column 0 along the robot's heading, azimuth decreasing with
    /// the column.
    pub fn geometry(&self) -> Result<ImageGeometry, SimRobotError> {
        if let Some(g) = &self.lens {
            g.validate()
                .map_err(|e| SimRobotError::Config(e.to_string()))?;
            return Ok(g.clone());
        }
        if !(self.vfov > 0.0 && self.vfov < PI) {
            return Err(SimRobotError::Config(format!(
                "vertical field of view {} degrees must be above 0 and below 180",
                self.vfov.to_degrees()
            )));
        }
        let g = ImageGeometry::cylindrical(self.width, self.rows, self.vfov);
        g.validate()
            .map_err(|e| SimRobotError::Config(e.to_string()))?;
        Ok(g)
    }
}

fn check_height(scene: &Scene, h: f64) -> Result<(), SimRobotError> {
    let ceiling = scene.size()[2];
    if h.is_finite() && h > 0.0 && h < ceiling {
        Ok(())
    } else {
        Err(SimRobotError::Config(format!(
            "camera height {h} m must be above the floor and below the {ceiling} m ceiling of '{}'",
            scene.name
        )))
    }
}

/// A grey frame from a rendered image, or black when `image` is `None`.
fn frame(image: Option<Gray>, width: u32, height: u32, sequence: u64) -> Frame {
    let data = match image {
        Some(img) => img.into_pixels(),
        None => vec![0; width as usize * height as usize],
    };
    Frame {
        width,
        height,
        channels: 1,
        data,
        sequence,
    }
}

fn camera_error(what: &str, pose: &Pose2, e: RenderError) -> DeviceError {
    DeviceError::Camera(format!(
        "simulated {what} at ({:.3}, {:.3}, {:.1} degrees): {e}",
        pose.x,
        pose.y,
        pose.heading.to_degrees()
    ))
}

/// A panoramic camera on the robot: each frame is the panorama of the scene at
/// the true pose (column 0, or the mirror's reference direction, along the
/// heading), grey: cylindrical, or what its configured lens sees.
pub struct SimPanoramaCamera {
    scene: Arc<Scene>,
    pose: PoseSource,
    geometry: ImageGeometry,
    camera_height: f64,
    supersample: Supersample,
    black: BlackFrames,
    sequence: u64,
}

impl std::fmt::Debug for SimPanoramaCamera {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SimPanoramaCamera")
            .field("scene", &self.scene.name)
            .field("geometry", &self.geometry)
            .field("camera_height", &self.camera_height)
            .field("sequence", &self.sequence)
            .finish()
    }
}

impl SimPanoramaCamera {
    /// A camera in `scene` that looks from wherever `pose` says the robot is.
    pub fn new(
        scene: Arc<Scene>,
        pose: PoseSource,
        config: PanoramaCameraConfig,
    ) -> Result<Self, SimRobotError> {
        let geometry = config.geometry()?;
        check_height(&scene, config.camera_height)?;
        let black = BlackFrames::default();
        black.set(config.black_frames);
        Ok(Self {
            scene,
            pose,
            geometry,
            camera_height: config.camera_height,
            supersample: config.supersample,
            black,
            sequence: 0,
        })
    }

    /// The geometry of its frames, to turn pixels into bearings.
    pub fn geometry(&self) -> &ImageGeometry {
        &self.geometry
    }

    /// Height of the camera above the floor, metres.
    pub fn camera_height(&self) -> f64 {
        self.camera_height
    }

    /// The switch of the black-frame fault.
    pub fn black_frames(&self) -> BlackFrames {
        self.black.clone()
    }
}

impl Camera for SimPanoramaCamera {
    fn capture(&mut self) -> BoxFuture<'_, Result<Frame, DeviceError>> {
        Box::pin(async move {
            let (w, h) = self.geometry.size();
            let image = if self.black.is_on() {
                None
            } else {
                let pose = (self.pose)();
                let img = self
                    .scene
                    .render_panorama(&pose, self.camera_height, &self.geometry, self.supersample)
                    .map_err(|e| camera_error("panorama", &pose, e))?;
                Some(img)
            };
            let f = frame(image, w, h, self.sequence);
            self.sequence += 1;
            Ok(f)
        })
    }
}

/// The pinhole camera on the pan-tilt unit, and the unit.
#[derive(Debug, Clone, PartialEq)]
pub struct PanTiltCameraConfig {
    /// The camera's intrinsics (640 x 480, 60 degrees across).
    pub intrinsics: Pinhole,
    /// Height of the camera above the floor, metres (1.0).
    pub camera_height: f64,
    /// Rays per pixel (2 x 2).
    pub supersample: Supersample,
    /// The unit's limits ([`PTU46_LIMITS`]).
    pub limits: PanTiltLimits,
    /// Start with black frames (see [`BlackFrames`]).
    pub black_frames: bool,
}

impl Default for PanTiltCameraConfig {
    fn default() -> Self {
        Self {
            intrinsics: Pinhole::from_hfov(640, 480, 60f64.to_radians()),
            camera_height: 1.0,
            supersample: Supersample::DEFAULT,
            limits: PTU46_LIMITS,
            black_frames: false,
        }
    }
}

type Head = Arc<Mutex<(f64, f64)>>;

fn lock(head: &Head) -> MutexGuard<'_, (f64, f64)> {
    head.lock().unwrap_or_else(|e| e.into_inner())
}

/// A simulated PTU-46: moves finish at once (on the simulated clock), and the
/// camera it carries ([`SimPinholeCamera`]) looks where it points.
#[derive(Debug)]
pub struct SimPanTilt {
    limits: PanTiltLimits,
    head: Head,
}

impl SimPanTilt {
    /// A unit at pan 0, tilt 0 (or the nearest position within its limits)
    /// and the pinhole camera on it, in `scene`, on the robot whose true pose
    /// `pose` gives.
    pub fn with_camera(
        scene: Arc<Scene>,
        pose: PoseSource,
        config: PanTiltCameraConfig,
    ) -> Result<(SimPanTilt, SimPinholeCamera), SimRobotError> {
        let l = config.limits;
        let ok = [l.pan_min, l.pan_max, l.tilt_min, l.tilt_max]
            .iter()
            .all(|v| v.is_finite())
            && l.pan_min <= l.pan_max
            && l.tilt_min <= l.tilt_max
            && l.tilt_min > -PI / 2.0
            && l.tilt_max < PI / 2.0;
        if !ok {
            return Err(SimRobotError::Config(format!(
                "pan-tilt limits {l:?}: each range must be ordered, tilts within +-90 degrees"
            )));
        }
        let head: Head = Arc::new(Mutex::new((
            0f64.clamp(l.pan_min, l.pan_max),
            0f64.clamp(l.tilt_min, l.tilt_max),
        )));
        let h = head.clone();
        let camera = SimPinholeCamera::on(scene, pose, Arc::new(move || *lock(&h)), &config)?;
        Ok((SimPanTilt { limits: l, head }, camera))
    }
}

/// Where a pan-tilt unit points: pan and tilt, radians.
pub type HeadSource = Arc<dyn Fn() -> (f64, f64) + Send + Sync>;

impl PanTilt for SimPanTilt {
    fn limits(&self) -> PanTiltLimits {
        self.limits
    }

    fn move_to(&mut self, pan: f64, tilt: f64) -> BoxFuture<'_, Result<(), DeviceError>> {
        Box::pin(async move {
            let l = self.limits;
            let inside =
                |v: f64, lo: f64, hi: f64| (lo - LIMIT_SLACK..=hi + LIMIT_SLACK).contains(&v);
            if !inside(pan, l.pan_min, l.pan_max) {
                return Err(DeviceError::OutOfRange(format!(
                    "pan {:.2} degrees: the unit pans {:.1} to {:.1}",
                    pan.to_degrees(),
                    l.pan_min.to_degrees(),
                    l.pan_max.to_degrees()
                )));
            }
            if !inside(tilt, l.tilt_min, l.tilt_max) {
                return Err(DeviceError::OutOfRange(format!(
                    "tilt {:.2} degrees: the unit tilts {:.1} to {:.1}",
                    tilt.to_degrees(),
                    l.tilt_min.to_degrees(),
                    l.tilt_max.to_degrees()
                )));
            }
            *lock(&self.head) = (
                pan.clamp(l.pan_min, l.pan_max),
                tilt.clamp(l.tilt_min, l.tilt_max),
            );
            Ok(())
        })
    }

    fn position(&mut self) -> BoxFuture<'_, Result<(f64, f64), DeviceError>> {
        Box::pin(async move { Ok(*lock(&self.head)) })
    }
}

/// The pinhole camera on a [`SimPanTilt`]: each frame is the view from the
/// true pose turned by the unit's pan and tilt, grey, x right and y down.
pub struct SimPinholeCamera {
    scene: Arc<Scene>,
    pose: PoseSource,
    intrinsics: Pinhole,
    camera_height: f64,
    supersample: Supersample,
    head: HeadSource,
    black: BlackFrames,
    sequence: u64,
}

impl std::fmt::Debug for SimPinholeCamera {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SimPinholeCamera")
            .field("scene", &self.scene.name)
            .field("intrinsics", &self.intrinsics)
            .field("camera_height", &self.camera_height)
            .field("sequence", &self.sequence)
            .finish()
    }
}

impl SimPinholeCamera {
    /// The pinhole camera of `config` on a pan-tilt unit that points where
    /// `head` says (the protocol simulator of the PTU-46, say), in `scene`,
    /// on the robot whose true pose `pose` gives.
    pub fn on(
        scene: Arc<Scene>,
        pose: PoseSource,
        head: HeadSource,
        config: &PanTiltCameraConfig,
    ) -> Result<Self, SimRobotError> {
        let k = config.intrinsics;
        k.validate()
            .map_err(|e| SimRobotError::Config(format!("invalid intrinsics: {e}")))?;
        check_height(&scene, config.camera_height)?;
        let black = BlackFrames::default();
        black.set(config.black_frames);
        Ok(SimPinholeCamera {
            scene,
            pose,
            intrinsics: k,
            camera_height: config.camera_height,
            supersample: config.supersample,
            head,
            black,
            sequence: 0,
        })
    }

    /// Its intrinsics.
    pub fn intrinsics(&self) -> Pinhole {
        self.intrinsics
    }

    /// Height of the camera above the floor, metres.
    pub fn camera_height(&self) -> f64 {
        self.camera_height
    }

    /// The switch of the black-frame fault.
    pub fn black_frames(&self) -> BlackFrames {
        self.black.clone()
    }
}

impl Camera for SimPinholeCamera {
    fn capture(&mut self) -> BoxFuture<'_, Result<Frame, DeviceError>> {
        Box::pin(async move {
            let k = self.intrinsics;
            let image = if self.black.is_on() {
                None
            } else {
                let pose = (self.pose)();
                let (pan, tilt) = (self.head)();
                let img = self
                    .scene
                    .render_pinhole(&pose, self.camera_height, pan, tilt, &k, self.supersample)
                    .map_err(|e| camera_error("pinhole view", &pose, e))?;
                Some(img)
            };
            let f = frame(image, k.width, k.height, self.sequence);
            self.sequence += 1;
            Ok(f)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use cataglyph_render::{presets, TextureSearch};

    fn grey_room() -> Arc<Scene> {
        let mut world = presets::load("square-room").unwrap();
        world.boxes.clear();
        let grey = cataglyph_render::world::Surface::Color { color: 0.5 };
        for s in [
            &mut world.walls.south,
            &mut world.walls.east,
            &mut world.walls.north,
            &mut world.walls.west,
            &mut world.floor,
        ] {
            *s = grey.clone();
        }
        Arc::new(Scene::new(&world, &TextureSearch::default()).unwrap())
    }

    fn at_centre() -> PoseSource {
        Arc::new(|| Pose2::new(2.0, 1.7, 0.0))
    }

    #[test]
    fn the_unit_takes_moves_within_its_limits() {
        let (mut ptu, _) =
            SimPanTilt::with_camera(grey_room(), at_centre(), PanTiltCameraConfig::default())
                .unwrap();
        let run = |f: BoxFuture<'_, Result<(), DeviceError>>| {
            tokio::runtime::Builder::new_current_thread()
                .build()
                .unwrap()
                .block_on(f)
        };
        // a hair beyond the limit (the sweep planner's rounding) is clamped
        run(ptu.move_to(PTU46_LIMITS.pan_max + 1e-9, 0.2)).unwrap();
        assert_eq!(*lock(&ptu.head), (PTU46_LIMITS.pan_max, 0.2));
        let e = run(ptu.move_to(0.0, 40f64.to_radians())).unwrap_err();
        assert!(e.to_string().contains("tilt"), "{e}");
        assert!(run(ptu.move_to(f64::NAN, 0.0)).is_err());
    }

    #[test]
    fn bad_units_and_cameras_are_refused() {
        let mut cfg = PanTiltCameraConfig::default();
        cfg.limits.pan_min = 1.0;
        cfg.limits.pan_max = -1.0;
        let e = SimPanTilt::with_camera(grey_room(), at_centre(), cfg).unwrap_err();
        assert!(e.to_string().contains("limits"), "{e}");
        let mut cfg = PanTiltCameraConfig::default();
        cfg.intrinsics.fx = 0.0;
        let e = SimPanTilt::with_camera(grey_room(), at_centre(), cfg).unwrap_err();
        assert!(e.to_string().contains("intrinsics"), "{e}");
        let cfg = PanTiltCameraConfig {
            camera_height: -1.0,
            ..PanTiltCameraConfig::default()
        };
        assert!(SimPanTilt::with_camera(grey_room(), at_centre(), cfg).is_err());
    }
}
