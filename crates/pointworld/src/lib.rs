//! The point world of the paper's Section 4.1, and [`experiments`], the paper's
//! sweeps over its disturbances.
//!
//! A rectangular room `[0, width] x [0, length]` with walls of `wall_height`;
//! feature points lie uniformly on the walls that carry them. The robot's camera,
//! `camera_height` above the floor, sees a feature when its elevation lies within
//! the vertical field of view; it gets nothing but the feature's bearing. Before
//! every projection the disturbances of the paper are applied afresh: Gaussian
//! noise on the feature positions, random removal of a fraction (occlusion), and
//! extra features at random places on the same walls.
//!
//! The robot homes by one of two [`PointSignal`]s: the paper's ALV over
//! everything it sees, or the ALV over the landmarks that the current view and
//! the goal's snapshot share ([`PointWorld::project_identified`] says which world
//! feature each bearing came from; extra features are nobody's).
#![deny(missing_docs)]

mod config;
pub mod experiments;
mod run;

pub use config::{ConfigError, PointSignal, SimConfig, PRESETS};
pub use run::{run_batch, run_homing, run_random, BatchSummary, RunFailure, RunOutcome};

use cataglyph_core::{Bearing, Pose2};
use nalgebra::Vector3;
use rand::Rng;
use rand_distr::{Distribution, Normal};

/// One wall of the room, counter-clockwise from the wall along the x axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Wall {
    /// `y = 0`, running along x.
    South,
    /// `x = width`.
    East,
    /// `y = length`.
    North,
    /// `x = 0`.
    West,
}

impl Wall {
    /// The walls that carry features when `n` of them do: one wall, then the
    /// adjacent one (a corner), then a U, then all four.
    pub fn first(n: u8) -> &'static [Wall] {
        const ORDER: [Wall; 4] = [Wall::South, Wall::East, Wall::North, Wall::West];
        &ORDER[..usize::from(n.clamp(1, 4))]
    }

    fn span(self, width: f64, length: f64) -> f64 {
        match self {
            Wall::South | Wall::North => width,
            Wall::East | Wall::West => length,
        }
    }

    /// The point `along` metres along the wall (counter-clockwise) at height `z`.
    fn point(self, along: f64, z: f64, width: f64, length: f64) -> Vector3<f64> {
        match self {
            Wall::South => Vector3::new(along, 0.0, z),
            Wall::East => Vector3::new(width, along, z),
            Wall::North => Vector3::new(width - along, length, z),
            Wall::West => Vector3::new(0.0, length - along, z),
        }
    }
}

/// A room with its feature points.
#[derive(Debug, Clone)]
pub struct PointWorld {
    /// Room extent along x, metres.
    pub width: f64,
    /// Room extent along y, metres.
    pub length: f64,
    /// Wall height, metres.
    pub wall_height: f64,
    /// The walls that carry features.
    pub walls: &'static [Wall],
    /// Feature positions, metres.
    pub features: Vec<Vector3<f64>>,
}

impl PointWorld {
    /// A world of `config`, features spread uniformly on its feature walls.
    pub fn generate<R: Rng + ?Sized>(config: &SimConfig, rng: &mut R) -> Self {
        let mut world = Self {
            width: config.width,
            length: config.length,
            wall_height: config.wall_height,
            walls: Wall::first(config.walls),
            features: Vec::with_capacity(config.features),
        };
        for _ in 0..config.features {
            let p = world.random_wall_point(rng);
            world.features.push(p);
        }
        world
    }

    /// A point drawn uniformly over the area of the feature walls.
    pub fn random_wall_point<R: Rng + ?Sized>(&self, rng: &mut R) -> Vector3<f64> {
        let total: f64 = self
            .walls
            .iter()
            .map(|w| w.span(self.width, self.length))
            .sum();
        let mut along = rng.gen_range(0.0..total);
        let z = rng.gen_range(0.0..self.wall_height);
        for &wall in self.walls {
            let span = wall.span(self.width, self.length);
            if along < span || wall == *self.walls.last().expect("at least one wall") {
                return wall.point(along.min(span), z, self.width, self.length);
            }
            along -= span;
        }
        unreachable!("the loop returns on the last wall")
    }

    /// What the robot at `pose` sees: the bearings (robot frame) of the features
    /// inside the camera's vertical field of view, after the disturbances of
    /// `config` are applied afresh. The bearings of [`project_identified`](Self::project_identified).
    pub fn project<R: Rng + ?Sized>(
        &self,
        pose: &Pose2,
        config: &SimConfig,
        rng: &mut R,
    ) -> Vec<Bearing> {
        self.project_identified(pose, config, rng).bearings
    }

    /// [`project`](Self::project), with the world feature each bearing came
    /// from: the same disturbances, drawn from `rng` in the same order.
    pub fn project_identified<R: Rng + ?Sized>(
        &self,
        pose: &Pose2,
        config: &SimConfig,
        rng: &mut R,
    ) -> Projection {
        let eye = Vector3::new(pose.x, pose.y, config.camera_height);
        let noise = (config.noise > 0.0).then(|| {
            Normal::new(0.0, config.noise).expect("noise sigma validated finite and >= 0")
        });
        let half_fov = 0.5 * config.vfov;
        let capacity = self.features.len() + config.extra;
        let mut seen = Projection {
            bearings: Vec::with_capacity(capacity),
            features: Vec::with_capacity(capacity),
        };
        let mut look = |p: Vector3<f64>, feature: Option<usize>, rng: &mut R| {
            let p = match &noise {
                Some(n) => p + Vector3::new(n.sample(rng), n.sample(rng), n.sample(rng)),
                None => p,
            };
            if let Some(b) = Bearing::from_vector(&(p - eye)) {
                if b.elevation.abs() <= half_fov {
                    seen.bearings.push(b.rotated(-pose.heading));
                    seen.features.push(feature);
                }
            }
        };
        for (i, &p) in self.features.iter().enumerate() {
            if config.occlusion > 0.0 && rng.gen_bool(config.occlusion) {
                continue;
            }
            look(p, Some(i), rng);
        }
        for _ in 0..config.extra {
            let p = self.random_wall_point(rng);
            look(p, None, rng);
        }
        seen
    }
}

/// One projection of a [`PointWorld`]: the bearings the robot sees and which
/// world feature each one is.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Projection {
    /// The bearings in the robot's frame, as [`PointWorld::project`] gives them.
    pub bearings: Vec<Bearing>,
    /// As long as `bearings`: `features[i]` is the index into
    /// [`PointWorld::features`] of the feature seen at `bearings[i]`, `None` for
    /// an extra feature placed at random for this projection alone.
    pub features: Vec<Option<usize>>,
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn features_lie_on_the_chosen_walls() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        for walls in 1..=4u8 {
            let cfg = SimConfig {
                walls,
                features: 400,
                ..SimConfig::paper()
            };
            let w = PointWorld::generate(&cfg, &mut rng);
            assert_eq!(w.features.len(), 400);
            let on = |p: &Vector3<f64>, wall: Wall| match wall {
                Wall::South => p.y == 0.0,
                Wall::East => p.x == cfg.width,
                Wall::North => p.y == cfg.length,
                Wall::West => p.x == 0.0,
            };
            for p in &w.features {
                assert!(
                    w.walls.iter().any(|&wall| on(p, wall)),
                    "{p:?} off walls {walls}"
                );
                assert!((0.0..=cfg.width).contains(&p.x) && (0.0..=cfg.length).contains(&p.y));
                assert!((0.0..cfg.wall_height).contains(&p.z));
            }
            // every chosen wall gets features
            for &wall in w.walls {
                assert!(w.features.iter().any(|p| on(p, wall)));
            }
        }
    }

    #[test]
    fn projection_respects_heading_and_field_of_view() {
        let mut rng = ChaCha8Rng::seed_from_u64(6);
        let cfg = SimConfig {
            noise: 0.0,
            occlusion: 0.0,
            extra: 0,
            ..SimConfig::paper()
        };
        let world = PointWorld {
            width: 4.0,
            length: 4.0,
            wall_height: 2.0,
            walls: Wall::first(4),
            features: vec![
                Vector3::new(4.0, 2.0, cfg.camera_height), // straight ahead of (2, 2)
                Vector3::new(2.0, 2.01, 2.0), // nearly overhead: outside the field of view
            ],
        };
        let facing_x = world.project(&Pose2::new(2.0, 2.0, 0.0), &cfg, &mut rng);
        assert_eq!(facing_x.len(), 1);
        assert!(facing_x[0].signed_azimuth().abs() < 1e-12);
        let facing_y = world.project(
            &Pose2::new(2.0, 2.0, std::f64::consts::FRAC_PI_2),
            &cfg,
            &mut rng,
        );
        assert!((facing_y[0].signed_azimuth() + std::f64::consts::FRAC_PI_2).abs() < 1e-12);
    }

    /// A projection's ids against the world: each names a world feature at
    /// most once, in the world's order, and (noise-free) the bearing beside it
    /// is that feature's.
    fn assert_ids_index_the_world(
        world: &PointWorld,
        cfg: &SimConfig,
        pose: &Pose2,
        seen: &Projection,
    ) {
        assert_eq!(seen.bearings.len(), seen.features.len());
        let ids: Vec<usize> = seen.features.iter().flatten().copied().collect();
        assert!(ids.windows(2).all(|w| w[0] < w[1]), "{ids:?}");
        for (b, f) in seen.bearings.iter().zip(&seen.features) {
            let Some(f) = *f else { continue };
            let p = world.features[f];
            let eye = Vector3::new(pose.x, pose.y, cfg.camera_height);
            let expected = Bearing::from_vector(&(p - eye))
                .unwrap()
                .rotated(-pose.heading);
            assert!(
                (b.signed_azimuth() - expected.signed_azimuth()).abs() < 1e-12
                    && (b.elevation - expected.elevation).abs() < 1e-12,
                "feature {f}: {b:?} against {expected:?}"
            );
        }
    }

    #[test]
    fn extra_features_have_no_id() {
        let mut rng = ChaCha8Rng::seed_from_u64(8);
        let cfg = SimConfig {
            features: 50,
            extra: 30,
            vfov: std::f64::consts::PI,
            ..SimConfig::paper()
        };
        let world = PointWorld::generate(&cfg, &mut rng);
        let pose = Pose2::new(1.3, 2.1, 0.7);
        let seen = world.project_identified(&pose, &cfg, &mut rng);
        // Everything is in view: the world's features first, each by its
        // index, then the extras, none with an id.
        let expected: Vec<Option<usize>> = (0..50).map(Some).chain([None; 30]).collect();
        assert_eq!(seen.features, expected);
        assert_ids_index_the_world(&world, &cfg, &pose, &seen);
    }

    #[test]
    fn occluded_and_unseen_features_are_absent() {
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let cfg = SimConfig {
            features: 400,
            occlusion: 0.5,
            ..SimConfig::paper()
        };
        let world = PointWorld::generate(&cfg, &mut rng);
        let pose = Pose2::new(0.8, 1.9, -2.0);
        let in_view = world
            .project_identified(
                &pose,
                &SimConfig {
                    occlusion: 0.0,
                    ..cfg.clone()
                },
                &mut rng,
            )
            .features;
        assert!(in_view.len() < 400, "the field of view hides some");
        let seen = world.project_identified(&pose, &cfg, &mut rng);
        assert_ids_index_the_world(&world, &cfg, &pose, &seen);
        // Half of what is in view, and nothing that is out of it.
        assert!(seen.features.iter().all(|f| in_view.contains(f)));
        let kept = seen.features.len() as f64 / in_view.len() as f64;
        assert!((kept - 0.5).abs() < 0.1, "kept {kept}");
        // A fresh half each time.
        let again = world.project_identified(&pose, &cfg, &mut rng);
        assert_ne!(seen.features, again.features);
        // All occluded: only the extras are left, and they have no id.
        let all_hidden = SimConfig {
            occlusion: 1.0,
            extra: 5,
            vfov: std::f64::consts::PI,
            ..cfg.clone()
        };
        let seen = world.project_identified(&pose, &all_hidden, &mut rng);
        assert_eq!(seen.features, vec![None; 5]);
    }

    #[test]
    fn ids_leave_the_bearings_and_the_random_stream_as_they_were() {
        let cfg = SimConfig {
            noise: 0.01,
            occlusion: 0.3,
            extra: 20,
            ..SimConfig::paper()
        };
        let world = PointWorld::generate(&cfg, &mut ChaCha8Rng::seed_from_u64(10));
        let pose = Pose2::new(2.0, 1.0, 0.3);
        let mut a = ChaCha8Rng::seed_from_u64(11);
        let mut b = a.clone();
        let plain = world.project(&pose, &cfg, &mut a);
        let identified = world.project_identified(&pose, &cfg, &mut b);
        assert_eq!(plain, identified.bearings);
        assert_eq!(a.gen::<u64>(), b.gen::<u64>());
    }

    #[test]
    fn occlusion_removes_the_asked_fraction() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let cfg = SimConfig {
            features: 2000,
            occlusion: 0.3,
            vfov: std::f64::consts::PI,
            ..SimConfig::paper()
        };
        let world = PointWorld::generate(&cfg, &mut rng);
        let pose = Pose2::new(cfg.width / 2.0, cfg.length / 2.0, 0.0);
        let seen = world.project(&pose, &cfg, &mut rng).len() as f64;
        assert!((seen / 2000.0 - 0.7).abs() < 0.04, "kept {seen}");
        let extra = SimConfig {
            occlusion: 0.0,
            extra: 100,
            ..cfg.clone()
        };
        assert_eq!(world.project(&pose, &extra, &mut rng).len(), 2100);
    }
}

/// The examples of the crate's README, run as doctests.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;
