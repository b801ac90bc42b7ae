//! What stops a navigation.

use std::time::Duration;

use cataglyph_core::PlaceId;
use thiserror::Error;

/// Why the loop stopped before the goal, or could not start. Every variant
/// leaves the robot stopped (the loop sends STOP before it returns one), and
/// each renders as one line that says what was wrong.
#[derive(Debug, Error)]
pub enum NavError {
    /// The base, the pan-tilt unit or the camera failed.
    #[error("robot: {0}")]
    Robot(#[from] cataglyph_robot_api::DeviceError),
    /// Features could not be extracted from a panorama.
    #[error("features: {0}")]
    Features(#[from] cataglyph_features::FeatureError),
    /// A pan-tilt sweep could not be registered.
    #[error("panorama: {0}")]
    Panorama(#[from] cataglyph_panorama::PanoramaError),
    /// Localisation failed (not "no place found": that is [`NavError::Lost`]).
    #[error("localisation: {0}")]
    Localize(#[from] cataglyph_localize::LocalizeError),
    /// No path to the goal, or an unknown place.
    #[error("planning: {0}")]
    Plan(#[from] cataglyph_planner::PlanError),
    /// The map cannot be navigated.
    #[error("map: {0}")]
    Map(#[from] MapProblem),
    /// The camera returned an image without content.
    #[error("camera: {0}")]
    Blind(#[from] BlindFrame),
    /// The robot does not know where it is, or no longer.
    #[error("lost: {0}")]
    Lost(#[from] LostReason),
    /// The time allowed for the navigation ran out.
    #[error("budget: the navigation took longer than {:.0} s", .0.as_secs_f64())]
    Budget(Duration),
    /// A setting that cannot work.
    #[error("configuration: {0}")]
    Config(#[from] ConfigProblem),
    /// A panorama's strip could not be made.
    #[error("strip: {0}")]
    Strip(#[from] cataglyph_core::strip::StripError),
    /// A worker thread (stitching, feature extraction) panicked.
    #[error("{task} panicked: {message}")]
    Panicked {
        /// What the thread was doing.
        task: &'static str,
        /// The panic, as the runtime reports it.
        message: String,
    },
    /// Stopped from outside (Ctrl-C).
    #[error("interrupted")]
    Interrupted,
}

/// What makes a map unfit to navigate by.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum MapProblem {
    /// A place without the compass heading its snapshot was taken at.
    #[error("place {id} ({name}) has no compass heading; ALV homing aligns every snapshot by the heading it was taken at")]
    NoCompass {
        /// The place's id.
        id: PlaceId,
        /// The place's name.
        name: String,
    },
    /// A place asked for by name or `#ID` that the map does not have.
    #[error(
        "no place '{0}' in the map (give a place name, or #ID; `cataglyph map info` lists them)"
    )]
    UnknownPlace(String),
    /// A place id the map does not have.
    #[error("no place #{0} in the map")]
    NoPlaceId(PlaceId),
    /// A place with no feature in the elevation band homing uses.
    #[error("place {0} has no feature in the homing band")]
    NoFeatureInBand(String),
    /// A place with no feature at all to home to.
    #[error("place {0} has no feature to home to")]
    NoFeatures(String),
    /// A recorded part of the map's provenance that does not read.
    #[error("the map's recorded {what} is not valid: {message}")]
    BadRecord {
        /// Which record: provenance, feature extractor, image geometry.
        what: &'static str,
        /// Why it does not read.
        message: String,
    },
    /// The stable ALV on a map without stability marks or model.
    #[error("--homing alv-stable needs the map's stability marks: {0}")]
    NoStability(String),
    /// A map built with a detector this program does not have.
    #[error("the map was built with the detector '{0}', which this program does not have")]
    UnknownDetector(String),
}

/// A camera frame that carries no image.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum BlindFrame {
    /// A byte count that does not match the frame's size, or no pixels.
    #[error("frame {sequence} is {width}x{height}x{channels} with {bytes} bytes")]
    Malformed {
        /// The frame's sequence number.
        sequence: u64,
        /// Width, pixels.
        width: u32,
        /// Height, pixels.
        height: u32,
        /// Channels.
        channels: u8,
        /// Bytes delivered.
        bytes: usize,
    },
    /// A channel count other than 1, 3 or 4.
    #[error("frame {sequence} has {channels} channels; 1, 3 or 4 expected")]
    Channels {
        /// The frame's sequence number.
        sequence: u64,
        /// Channels.
        channels: u8,
    },
    /// A frame of another size than the panoramas of the camera's geometry.
    #[error("frame {sequence} is {width}x{height}; the camera's panoramas are {expected_width}x{expected_height}")]
    Size {
        /// The frame's sequence number.
        sequence: u64,
        /// Width, pixels.
        width: u32,
        /// Height, pixels.
        height: u32,
        /// The geometry's width.
        expected_width: u32,
        /// The geometry's height.
        expected_height: u32,
    },
    /// Every pixel within [`crate::source::BLANK_CONTRAST`] grey levels.
    #[error("frame {sequence} is blank (every pixel between {lo} and {hi})")]
    Blank {
        /// The frame's sequence number.
        sequence: u64,
        /// The darkest level.
        lo: u8,
        /// The brightest level.
        hi: u8,
    },
}

/// Why the robot does not know where it is.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum LostReason {
    /// The link to the base went down.
    #[error("the link to the base is down: {0}")]
    LinkDown(String),
    /// The base sent no state in time.
    #[error("no state from the base in {:.1} s", .0.as_secs_f64())]
    NoState(Duration),
    /// No place of the map matches the panorama.
    #[error("no place of the map matches the panorama ({features} features): the robot is off the map or cannot see")]
    NoMatch {
        /// Features of the panorama.
        features: usize,
    },
    /// Localised again and again, and never at a place it could confirm.
    #[error("{0} localisations, and no place where the robot believed it was could be reached and confirmed")]
    Unconfirmed(u32),
    /// The heading source has given no heading yet (no compass reading, no
    /// visual fix).
    #[error(
        "no heading: the {mode} heading source has given none (no compass reading, no visual fix)"
    )]
    NoHeading {
        /// The heading mode (`robot`, `visual`, `fused`).
        mode: &'static str,
    },
    /// Odometry carried the heading as far as it may, and still no reading
    /// or fix.
    #[error("no heading: the {mode} heading source gave no reading or fix for {driven_m:.2} m of driving, and odometry carries a heading {limit_m:.1} m at most")]
    StaleHeading {
        /// The heading mode.
        mode: &'static str,
        /// Metres driven on odometry alone.
        driven_m: f64,
        /// The most allowed.
        limit_m: f64,
    },
    /// The goal is blocked at every approach: every edge to it.
    #[error("the goal {place} cannot be reached: blocked at every approach ({blocked_legs} legs to it blocked)")]
    Unreachable {
        /// The goal.
        place: String,
        /// Its legs that ended blocked.
        blocked_legs: u32,
    },
    /// A homing leg on its own ([`crate::Navigator::home`]) ended without
    /// arriving.
    #[error("homing to {place} did not arrive: {why}")]
    NotHome {
        /// The place.
        place: String,
        /// How the leg ended.
        why: String,
    },
}

/// A setting of the loop that cannot work.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ConfigProblem {
    /// A step length that is not a positive number of metres.
    #[error("step and arrival steps must be positive metres")]
    Steps,
    /// Arrival steps not below the step.
    #[error("arrival steps ({arrival} and {via} m) must be below the step ({step} m)")]
    ArrivalSteps {
        /// The arrival step at the goal, metres.
        arrival: f64,
        /// The arrival step at a place on the way, metres.
        via: f64,
        /// The step, metres.
        step: f64,
    },
    /// An odometry gate whose base is not a positive distance, whose part
    /// per metre is negative, or whose direction margin is not an angle of
    /// 0 to 180 degrees.
    #[error("the odometry gate needs a positive base, a part per metre of 0 or more and a direction margin of 0 to 180 degrees")]
    OdometryGate,
    /// A last metre of recovery that is not a positive distance.
    #[error("the last metre of recovery must be a positive distance")]
    LastMetre,
    /// A parallax threshold that is not a positive number of radians.
    #[error("arrival and at-place parallaxes must be positive radians")]
    Parallaxes,
    /// A speed that is not positive.
    #[error("speeds must be positive")]
    Speeds,
    /// Avoidance settings that cannot work.
    #[error("avoidance: the radius and the resolution must be positive, the clearance and the stop gap not negative, the detour within 180 degrees")]
    Avoidance,
    /// The base's sonar ring cannot work: why.
    #[error("sonar ring: {0}")]
    SonarRing(String),
    /// Heading settings that cannot work.
    #[error(
        "heading: the odometry distance and the gate must be positive, the bias gain within (0, 1]"
    )]
    Heading,
    /// A drive of a distance that is not a number of metres.
    #[error("a drive of {0} m: a distance is a finite number of metres")]
    Distance(f64),
    /// A sweep that took no view.
    #[error("the sweep took no view")]
    NoView,
}
