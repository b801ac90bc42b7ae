//! What stops a navigation.

use thiserror::Error;

/// Why the loop stopped before the goal, or could not start. Every variant
/// leaves the robot stopped (the loop sends STOP before it returns one).
#[derive(Debug, Error)]
pub enum NavError {
    /// The base, the pan-tilt unit or the camera failed.
    #[error("robot: {0}")]
    Robot(#[from] cataglyph_robot::RobotError),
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
    /// The map cannot be navigated (no compass headings, no features).
    #[error("map: {0}")]
    Map(String),
    /// The camera returned an image without content.
    #[error("camera: {0}")]
    Blind(String),
    /// The robot does not know where it is, or no longer.
    #[error("lost: {0}")]
    Lost(String),
    /// A budget of steps or time ran out.
    #[error("budget: {0}")]
    Budget(String),
    /// A setting that cannot work.
    #[error("configuration: {0}")]
    Config(String),
    /// Stopped from outside (Ctrl-C).
    #[error("interrupted")]
    Interrupted,
}
