//! How well each heading source knows where the robot faces: panoramas
//! rendered at random poses and headings in a map's world (a third of them
//! in dimmer light, a third in a brighter, more directional one), each
//! source's heading against the truth.
//!
//! - `robot`: the simulated magnetic compass ([`CompassFaults`] on top of its
//!   Gaussian noise, as `navigate --robot sim` makes it);
//! - `map`: the verified geometry against the best place of a global
//!   localisation ([`map_fix`]);
//! - `strip`: the image-difference compass alone: the panorama's strip
//!   against every place's, the place and rotation of least difference;
//! - `visual`: what `navigate --compass visual` takes: the map's fix, else
//!   the strip's against the localised place ([`visual_fix`]);
//! - `fused`: the magnetic compass corrected by the visual fixes, one
//!   [`HeadingTracker`] carried through the queries in order.
//!
//! A query where a source gives no heading is one of its failures; the
//! error figures are over the others.

use std::sync::Arc;

use anyhow::{bail, Context, Result};
use cataglyph_core::angle::wrap_pi;
use cataglyph_core::Pose2;
use cataglyph_nav::heading::{map_fix, strip_compass, visual_fix, HeadingConfig, VisualFix};
use cataglyph_nav::{HeadingMode, HeadingTracker, PanoramaSource};
use cataglyph_render::world::Lighting;
use cataglyph_render::{Scene, World};
use cataglyph_robot_api::compass::{CompassFaultState, CompassFaults};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::Serialize;

use crate::navigate::Session;
use crate::world::scene_of;

/// What to measure.
#[derive(Debug, Clone, PartialEq)]
pub struct CompassEvalOptions {
    /// Queries.
    pub queries: usize,
    /// Faults of the simulated magnetic compass (an indoor field of 40
    /// degrees by default).
    pub faults: CompassFaults,
    /// Standard deviation of the magnetic compass's noise, radians (3 degrees).
    pub sigma: f64,
    /// The seed of the poses, headings and compass noise.
    pub seed: u64,
}

impl Default for CompassEvalOptions {
    fn default() -> Self {
        Self {
            queries: 200,
            faults: "field:40".parse().expect("a valid fault"),
            sigma: 3f64.to_radians(),
            seed: 1,
        }
    }
}

/// The heading sources measured, in the order of the rows.
pub const SOURCES: [&str; 5] = ["robot", "map", "strip", "visual", "fused"];

/// One query: where it was taken and what each source said.
#[derive(Debug, Clone, Serialize)]
pub struct CompassQuery {
    /// The true pose.
    pub pose: Pose2,
    /// The light: 0 the world's own, 1 dimmer, 2 brighter and from the side.
    pub light: u8,
    /// The error of each source, radians (`None`: no heading), in the
    /// order of [`SOURCES`].
    pub errors: [Option<f64>; 5],
}

/// One row of `eval compass`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CompassRow {
    /// The heading source.
    pub source: String,
    /// Queries with a heading from it.
    pub n: usize,
    /// Median absolute error, degrees.
    pub median_deg: Option<f64>,
    /// 95th percentile, degrees.
    pub p95_deg: Option<f64>,
    /// Largest, degrees.
    pub max_deg: Option<f64>,
    /// Queries where it gave no heading.
    pub failures: usize,
}

/// The measurement: every query and the rows.
#[derive(Debug, Clone, Serialize)]
pub struct CompassEval {
    /// Every query.
    pub queries: Vec<CompassQuery>,
    /// One row per source.
    pub rows: Vec<CompassRow>,
}

/// The three lights of the queries: the world's own, dimmer, and brighter
/// from one side.
fn lights(world: &World) -> [Lighting; 3] {
    let own = world.lighting;
    [
        own,
        Lighting {
            brightness: own.brightness * 0.6,
            ..own
        },
        Lighting {
            brightness: own.brightness * 1.3,
            directional: 0.6,
            azimuth_deg: own.azimuth_deg + 120.0,
            elevation_deg: 20.0,
        },
    ]
}

/// The row of one source over its errors (radians; `None`: a failure).
fn row(source: &str, errors: impl Iterator<Item = Option<f64>>) -> CompassRow {
    let mut failures = 0;
    let mut deg: Vec<f64> = Vec::new();
    for e in errors {
        match e {
            Some(e) => deg.push(e.abs().to_degrees()),
            None => failures += 1,
        }
    }
    deg.sort_by(f64::total_cmp);
    // The nearest-rank percentile.
    let rank = |q: f64| {
        (!deg.is_empty()).then(|| {
            let i = ((q * deg.len() as f64).ceil() as usize).clamp(1, deg.len());
            deg[i - 1]
        })
    };
    CompassRow {
        source: source.to_string(),
        n: deg.len(),
        median_deg: rank(0.5),
        p95_deg: rank(0.95),
        max_deg: deg.last().copied(),
        failures,
    }
}

/// Random poses on free floor within the places' extent, seeded.
fn query_poses(
    session: &Session,
    world: &World,
    scene: &Scene,
    options: &CompassEvalOptions,
) -> Result<Vec<Pose2>> {
    let posed: Vec<Pose2> = session
        .places
        .places()
        .iter()
        .filter_map(|p| p.pose)
        .collect();
    if posed.is_empty() {
        bail!("the map's places have no pose: queries need the truth");
    }
    let (x0, x1, y0, y1) = posed.iter().fold(
        (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ),
        |(a, b, c, d), p| (a.min(p.x), b.max(p.x), c.min(p.y), d.max(p.y)),
    );
    let mut rng = ChaCha8Rng::seed_from_u64(options.seed);
    let mut out = Vec::with_capacity(options.queries);
    let mut tries = 0usize;
    while out.len() < options.queries {
        tries += 1;
        if tries > 1000 * options.queries.max(1) {
            bail!("no free floor for queries within the places' extent");
        }
        let pose = Pose2::new(
            rng.gen_range(x0..=x1),
            rng.gen_range(y0..=y1),
            rng.gen_range(-std::f64::consts::PI..std::f64::consts::PI),
        );
        if session.can_stand(world, scene, pose) {
            out.push(pose);
        }
    }
    Ok(out)
}

/// The image-difference compass alone: the strip against every place's,
/// the heading at the place and rotation of least difference.
fn strip_alone(session: &Session, strip: &cataglyph_core::Strip) -> Option<f64> {
    session
        .places
        .places()
        .iter()
        .filter_map(|p| strip_compass(p, strip))
        .min_by(|a, b| a.0.difference.total_cmp(&b.0.difference))
        .map(|(_, h)| h)
}

/// Measures every heading source on `options.queries` rendered panoramas in
/// `world` (`dir`: the folder of its file, for textures); `progress(done,
/// total)` after each query.
pub fn measure(
    session: &Session,
    world: &World,
    dir: Option<&std::path::Path>,
    options: &CompassEvalOptions,
    progress: impl Fn(usize, usize),
) -> Result<CompassEval> {
    if options.queries == 0 {
        bail!("at least one query");
    }
    options.faults.validate().map_err(anyhow::Error::msg)?;
    if !(options.sigma.is_finite() && options.sigma >= 0.0) {
        bail!("the compass noise must be a non-negative angle");
    }
    if session.camera.strip.is_none() {
        bail!("the map stores no strips (made before they were): rebuild it with `cataglyph map build` for the image-difference compass");
    }
    let scenes: Vec<Arc<Scene>> = lights(world)
        .into_iter()
        .map(|l| {
            let mut w = world.clone();
            w.lighting = l;
            scene_of(&w, dir).map(Arc::new)
        })
        .collect::<Result<_>>()?;
    let poses = query_poses(session, world, &scenes[0], options)?;
    let runtime = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()?;
    let mut noise = ChaCha8Rng::seed_from_u64(options.seed ^ 0x636f_6d70);
    let mut fault_state = CompassFaultState::new();
    let config = HeadingConfig::default();
    let mut fused = HeadingTracker::new(HeadingMode::Fused, config);
    let mut queries = Vec::with_capacity(poses.len());
    for (i, &pose) in poses.iter().enumerate() {
        let light = (i % 3) as u8;
        let truth_pose = pose;
        let truth: cataglyph_sim::PoseSource = Arc::new(move || truth_pose);
        let mut camera = session.sim_camera_in(scenes[usize::from(light)].clone(), truth)?;
        let obs = runtime
            .block_on(camera.acquire(true))
            .with_context(|| format!("query {i} at {pose:?}"))?;
        let strip = obs.strip.as_ref().context("the camera made no strip")?;
        let loc = session.places.recognizer().localize(&obs.features)?;
        let best = loc.best();
        let place = best.and_then(|h| session.places.place(h.place));
        let map = best.zip(place).map(|(h, p)| map_fix(p, h));
        let strip_heading = strip_alone(session, strip);
        let visual = place.and_then(|p| visual_fix(p, best, Some(strip), config.min_distinctness));
        let n: f64 = StandardNormal.sample(&mut noise);
        let compass = options.faults.read(
            pose.heading,
            pose.x,
            pose.y,
            options.sigma * n,
            &mut fault_state,
        );
        // Odometry is the truth here: the queries are independent views.
        let fused_heading = fused
            .update(pose, compass, visual)
            .ok()
            .map(|(h, _)| h.value);
        let err = |h: Option<f64>| h.map(|h| wrap_pi(h - pose.heading));
        queries.push(CompassQuery {
            pose,
            light,
            errors: [
                err(compass),
                err(map),
                err(strip_heading),
                err(visual.map(VisualFix::heading)),
                err(fused_heading),
            ],
        });
        progress(i + 1, poses.len());
    }
    let rows = SOURCES
        .iter()
        .enumerate()
        .map(|(k, s)| row(s, queries.iter().map(|q| q.errors[k])))
        .collect();
    Ok(CompassEval { queries, rows })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_take_percentiles_by_rank_and_count_failures() {
        let r = row(
            "map",
            [Some(0.01), None, Some(-0.02), Some(0.03), None]
                .into_iter()
                .map(|e: Option<f64>| e.map(f64::to_radians)),
        );
        assert_eq!((r.n, r.failures), (3, 2));
        assert!((r.median_deg.unwrap() - 0.02).abs() < 1e-12);
        assert!((r.p95_deg.unwrap() - 0.03).abs() < 1e-12);
        assert!((r.max_deg.unwrap() - 0.03).abs() < 1e-12);
        let none = row("strip", [None, None].into_iter());
        assert_eq!((none.n, none.failures, none.median_deg), (0, 2, None));
    }
}
