//! The catchment of a map's places: from how far around a place, and how
//! reliably, a homing signal alone brings the simulated robot back. For each
//! place the robot starts on rings around it (free floor only), homes with
//! the signal ([`Session::home`]: one leg, no localisation, no
//! confirmation), and counts as returned when it ends within a radius of the
//! place: the return ratio of the homing literature (Vardy and Möller).

use std::f64::consts::TAU;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;

use anyhow::{bail, Result};
use cataglyph_core::{PlaceId, Pose2};
use cataglyph_homing::HomingSignal;
use cataglyph_localize::LandmarkSource;
use cataglyph_nav::NavConfig;
use cataglyph_render::{Scene, World};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::Serialize;

use crate::navigate::{Job, Session};
use crate::plot::{draw_world, floor_chart, PlotError};

/// What to measure.
#[derive(Debug, Clone, PartialEq)]
pub struct CatchmentOptions {
    /// The signals, each measured from the same starts.
    pub signals: Vec<HomingSignal>,
    /// The landmarks the matched ALV and scale space home on.
    pub landmarks: LandmarkSource,
    /// The outermost ring, metres.
    pub radius: f64,
    /// The innermost ring and the distance between rings, metres.
    pub ring_step: f64,
    /// Starts on each ring (evenly spaced, a seeded random offset per ring).
    pub per_ring: u32,
    /// The places measured (`None`: every place with a pose).
    pub places: Option<Vec<PlaceId>>,
    /// A start has returned when the robot ends this close to the place,
    /// metres.
    pub returned_within: f64,
    /// The seed of the starts' offsets and headings and of the robot's noise.
    pub seed: u64,
}

impl Default for CatchmentOptions {
    /// The measurement: rings 0.25 to 1.5 m, eight starts each,
    /// returned within 0.15 m, every place, the matched ALV.
    fn default() -> Self {
        Self {
            signals: vec![HomingSignal::AlvMatched],
            landmarks: LandmarkSource::Matches,
            radius: 1.5,
            ring_step: 0.25,
            per_ring: 8,
            places: None,
            returned_within: 0.15,
            seed: 1,
        }
    }
}

impl CatchmentOptions {
    fn check(&self) -> Result<()> {
        let positive = |v: f64| v.is_finite() && v > 0.0;
        if !(positive(self.radius) && positive(self.ring_step) && positive(self.returned_within)) {
            bail!("the radius, the ring step and the return radius must be positive metres");
        }
        if self.ring_step > self.radius {
            bail!(
                "the ring step ({} m) is larger than the radius ({} m): no ring",
                self.ring_step,
                self.radius
            );
        }
        if self.per_ring == 0 {
            bail!("at least one start per ring");
        }
        if self.signals.is_empty() {
            bail!("no homing signal to measure");
        }
        Ok(())
    }

    /// The ring radii, innermost first.
    fn rings(&self) -> Vec<f64> {
        let n = (self.radius / self.ring_step + 1e-9).floor() as u32;
        (1..=n).map(|k| f64::from(k) * self.ring_step).collect()
    }
}

/// One start and how it ended.
#[derive(Debug, Clone, Serialize)]
pub struct CatchmentStart {
    /// The place homed to.
    pub place: String,
    /// The signal.
    pub signal: HomingSignal,
    /// Where the robot started.
    pub start: Pose2,
    /// Where it ended (the simulation's truth).
    pub end: Pose2,
    /// Its distance from the place at the start, metres.
    pub distance: f64,
    /// Whether it ended within the return radius.
    pub returned: bool,
    /// Driven path length over the start's distance.
    pub path_ratio: f64,
    /// Homing steps.
    pub steps: u32,
    /// Why the leg ended without arriving, if it did.
    pub failure: Option<String>,
}

/// The figures of one place (or `"all"`) and one signal.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CatchmentRow {
    /// The place's name, or `"all"`.
    pub place: String,
    /// The signal.
    pub signal: HomingSignal,
    /// Starts on free floor.
    pub starts: usize,
    /// Starts that returned.
    pub returned: usize,
    /// `returned / starts`.
    pub return_ratio: f64,
    /// Mean path ratio of the returned starts.
    pub mean_path_ratio: Option<f64>,
    /// Mean steps of the returned starts.
    pub mean_steps: Option<f64>,
}

/// Every start and the rows: per place and signal, then one `"all"` row per
/// signal.
#[derive(Debug, Clone)]
pub struct Catchment {
    /// Every start, by place, signal and ring.
    pub starts: Vec<CatchmentStart>,
    /// The figures.
    pub rows: Vec<CatchmentRow>,
}

/// The starts around `place`: on each ring, `per_ring` evenly spaced points
/// from a random offset, each with a random heading; those where the
/// simulated robot cannot stand (in a box, against a wall) or the camera
/// cannot be (outside the room) are left out.
fn starts_around(
    session: &Session,
    world: &World,
    scene: &Scene,
    place: Pose2,
    options: &CatchmentOptions,
    rng: &mut ChaCha8Rng,
) -> Vec<Pose2> {
    let mut out = Vec::new();
    for r in options.rings() {
        let offset = rng.gen_range(0.0..TAU);
        for k in 0..options.per_ring {
            let a = offset + TAU * f64::from(k) / f64::from(options.per_ring);
            let heading = rng.gen_range(-std::f64::consts::PI..std::f64::consts::PI);
            let pose = Pose2::new(place.x + r * a.cos(), place.y + r * a.sin(), heading);
            if session.can_stand(world, scene, pose) {
                out.push(pose);
            }
        }
    }
    out
}

/// One homing run of the measurement.
#[derive(Debug, Clone, Copy)]
struct Attempt<'a> {
    /// The place homed to, its pose and its name.
    place: (PlaceId, Pose2, &'a str),
    /// Where the robot starts.
    start: Pose2,
    /// The signal.
    signal: HomingSignal,
    /// The seed of the robot's noise and the loop's random steps.
    seed: u64,
}

/// One homing leg of `attempt`, the simulated robot with `navigate`'s
/// default noise.
fn home_once(
    session: &Session,
    world: &World,
    scene: &Arc<Scene>,
    attempt: Attempt<'_>,
    options: &CatchmentOptions,
) -> Result<CatchmentStart> {
    let Attempt {
        place: (place, pose, name),
        start,
        signal,
        seed,
    } = attempt;
    let job = Job {
        config: NavConfig {
            signal,
            landmarks: options.landmarks,
            confirm: false,
            seed,
            ..NavConfig::default()
        },
        start: Some(start),
        seed,
        // The signal alone: no sonar steers it round what it hears.
        sonar: false,
        ..Job::new(place)
    };
    let robot = session.sim_robot(world, &job)?;
    let mut camera = session.sim_camera_in(scene.clone(), robot.truth_source())?;
    let runtime = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()?;
    let result = runtime.block_on(session.home(&job, &robot, &mut camera));
    let (report, failure) = match result {
        Ok(r) => (r, None),
        Err(f) => {
            let why = f.error.to_string();
            (*f.report, Some(why))
        }
    };
    let end = robot.truth();
    let driven = Pose2::path_length(&robot.trajectory());
    let distance = start.distance_to(&pose);
    let returned = end.distance_to(&pose) <= options.returned_within;
    Ok(CatchmentStart {
        place: name.to_string(),
        signal,
        start,
        end,
        distance,
        returned,
        path_ratio: driven / distance,
        steps: report.legs.iter().map(|l| l.steps).sum(),
        failure,
    })
}

/// The figures of `starts` (all of one place, or all of one signal).
fn row(place: &str, signal: HomingSignal, starts: &[&CatchmentStart]) -> CatchmentRow {
    let back: Vec<&&CatchmentStart> = starts.iter().filter(|s| s.returned).collect();
    let mean = |f: &dyn Fn(&CatchmentStart) -> f64| {
        (!back.is_empty()).then(|| back.iter().map(|s| f(s)).sum::<f64>() / back.len() as f64)
    };
    CatchmentRow {
        place: place.to_string(),
        signal,
        starts: starts.len(),
        returned: back.len(),
        return_ratio: if starts.is_empty() {
            0.0
        } else {
            back.len() as f64 / starts.len() as f64
        },
        mean_path_ratio: mean(&|s| s.path_ratio),
        mean_steps: mean(&|s| f64::from(s.steps)),
    }
}

/// Measures the catchment of the places of `session`'s map in `world`
/// (`scene` its rendering); `progress(done, total)` after each start.
/// Starts run in parallel; the result does not depend on the number of
/// threads (every start has its own seed).
pub fn measure(
    session: &Session,
    world: &World,
    scene: &Arc<Scene>,
    options: &CatchmentOptions,
    progress: impl Fn(usize, usize) + Sync,
) -> Result<Catchment> {
    options.check()?;
    let places: Vec<(PlaceId, Pose2, String)> = session
        .places
        .places()
        .iter()
        .filter(|p| {
            options
                .places
                .as_ref()
                .is_none_or(|ids| ids.contains(&p.id))
        })
        .filter_map(|p| Some((p.id, p.pose?, p.name.clone())))
        .collect();
    if places.is_empty() {
        bail!("no place to measure: the map's places have no pose, or none was chosen");
    }
    let mut rng = ChaCha8Rng::seed_from_u64(options.seed);
    let mut tasks = Vec::new();
    for (place, pose, name) in &places {
        for start in starts_around(session, world, scene, *pose, options, &mut rng) {
            for &signal in &options.signals {
                tasks.push((*place, *pose, name.as_str(), start, signal));
            }
        }
    }
    let done = AtomicUsize::new(0);
    let total = tasks.len();
    let starts = tasks
        .par_iter()
        .enumerate()
        .map(|(i, &(place, pose, name, start, signal))| {
            // The same start has the same noise whichever signal homes from it.
            let seed = options
                .seed
                .wrapping_add((i / options.signals.len()) as u64);
            let s = home_once(
                session,
                world,
                scene,
                Attempt {
                    place: (place, pose, name),
                    start,
                    signal,
                    seed,
                },
                options,
            );
            progress(done.fetch_add(1, Ordering::Relaxed) + 1, total);
            s
        })
        .collect::<Result<Vec<_>>>()?;
    let mut rows = Vec::new();
    for &signal in &options.signals {
        for (_, _, name) in &places {
            let of: Vec<&CatchmentStart> = starts
                .iter()
                .filter(|s| s.signal == signal && &s.place == name)
                .collect();
            rows.push(row(name, signal, &of));
        }
        let all: Vec<&CatchmentStart> = starts.iter().filter(|s| s.signal == signal).collect();
        rows.push(row("all", signal, &all));
    }
    Ok(Catchment { starts, rows })
}

/// Draws the starts of `place` with `signal` to an SVG file: the room and
/// its boxes, the map's places (black), the place (a green ring of the
/// return radius), and from each start (a circle: blue returned, red not) a
/// line to where the robot ended.
pub fn plot_place(
    path: &std::path::Path,
    session: &Session,
    world: &World,
    catchment: &Catchment,
    place: &str,
    signal: HomingSignal,
    returned_within: f64,
) -> Result<(), PlotError> {
    use plotters::prelude::*;
    let err = |e: &dyn std::fmt::Display| PlotError {
        path: path.display().to_string(),
        message: e.to_string(),
    };
    let starts: Vec<&CatchmentStart> = catchment
        .starts
        .iter()
        .filter(|s| s.place == place && s.signal == signal)
        .collect();
    let centre = session
        .places
        .place_named(place)
        .and_then(|p| p.pose)
        .ok_or_else(|| err(&format!("no place '{place}' with a pose in the map")))?;
    let (w, l) = (world.room.width, world.room.length);
    let px_per_m = 640.0 / w.max(l);
    let size = ((w * px_per_m) as u32 + 80, (l * px_per_m) as u32 + 80);
    let root = SVGBackend::new(path, size).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let back = starts.iter().filter(|s| s.returned).count();
    let caption = format!(
        "catchment of {place}, {signal}: {back} of {} starts returned",
        starts.len()
    );
    let mut chart =
        floor_chart(&root, &caption, -0.1..w + 0.1, -0.1..l + 0.1).map_err(|e| err(&e))?;
    draw_world(&mut chart, world).map_err(|e| err(&e))?;
    chart
        .draw_series(session.places.places().iter().filter_map(|p| {
            let q = p.pose?;
            Some(Circle::new((q.x, q.y), 2, BLACK.filled()))
        }))
        .map_err(|e| err(&e))?;
    for s in &starts {
        let colour = if s.returned { BLUE } else { RED };
        chart
            .draw_series(LineSeries::new(
                [(s.start.x, s.start.y), (s.end.x, s.end.y)],
                colour.mix(0.6).stroke_width(1),
            ))
            .map_err(|e| err(&e))?;
        chart
            .draw_series([Circle::new(
                (s.start.x, s.start.y),
                4,
                colour.stroke_width(2),
            )])
            .map_err(|e| err(&e))?;
    }
    let ring = (returned_within * px_per_m).round().max(3.0) as i32;
    chart
        .draw_series([Circle::new(
            (centre.x, centre.y),
            ring,
            GREEN.stroke_width(2),
        )])
        .map_err(|e| err(&e))?;
    root.present().map_err(|e| err(&e))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rings_and_bad_options() {
        let o = CatchmentOptions::default();
        assert_eq!(o.rings(), [0.25, 0.5, 0.75, 1.0, 1.25, 1.5]);
        assert!(o.check().is_ok());
        for bad in [
            CatchmentOptions {
                radius: 0.0,
                ..o.clone()
            },
            CatchmentOptions {
                ring_step: 2.0,
                ..o.clone()
            },
            CatchmentOptions {
                per_ring: 0,
                ..o.clone()
            },
            CatchmentOptions {
                signals: vec![],
                ..o.clone()
            },
            CatchmentOptions {
                returned_within: f64::NAN,
                ..o.clone()
            },
        ] {
            assert!(bad.check().is_err(), "{bad:?}");
        }
    }

    #[test]
    fn rows_count_the_returned_starts() {
        let start = |returned, path_ratio, steps| CatchmentStart {
            place: "a".into(),
            signal: HomingSignal::Alv,
            start: Pose2::new(0.0, 0.0, 0.0),
            end: Pose2::new(0.0, 0.0, 0.0),
            distance: 1.0,
            returned,
            path_ratio,
            steps,
            failure: None,
        };
        let s = [
            start(true, 1.2, 4),
            start(false, 9.0, 40),
            start(true, 1.4, 6),
        ];
        let r = row("a", HomingSignal::Alv, &s.iter().collect::<Vec<_>>());
        assert_eq!((r.starts, r.returned), (3, 2));
        assert!((r.return_ratio - 2.0 / 3.0).abs() < 1e-12);
        assert!((r.mean_path_ratio.unwrap() - 1.3).abs() < 1e-12);
        assert_eq!(r.mean_steps, Some(5.0));
        let none = row("b", HomingSignal::Alv, &[]);
        assert_eq!((none.return_ratio, none.mean_steps), (0.0, None));
    }
}
