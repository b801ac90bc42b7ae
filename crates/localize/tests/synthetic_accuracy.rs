//! The synthetic accuracy requirement of global localisation (issue 6): random
//! relative poses, 200 correspondences with bearings all around the sphere,
//! 0.2 degree noise and 50 % outliers; the rotation must come out within 0.5
//! degree and the translation direction within 2 degrees, for the eight-point
//! solver on general motion and the flat-world solvers on planar motion.
use cataglyph_localize::essential::refine::{refine, Motion};
use cataglyph_localize::essential::{
    rotation_error, Correspondence, EightPoint, PlanarLinear, PlanarTwoPoint, RelativePose,
};
use cataglyph_localize::ransac::{ransac, Estimator, RansacConfig, Scoring};
use nalgebra::{Rotation3, Unit, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal, UnitSphere};

const POINTS: usize = 200;
const OUTLIERS: usize = 100;
const NOISE_DEG: f64 = 0.2;
const TRIALS: usize = 25;

fn unit(rng: &mut ChaCha8Rng) -> Vector3<f64> {
    Vector3::from(UnitSphere.sample(rng))
}

/// A bearing turned by a random small angle: Gaussian with `sigma` radians on
/// each of the two tangent directions.
fn perturb(rng: &mut ChaCha8Rng, f: &Vector3<f64>, sigma: f64) -> Vector3<f64> {
    let n = Normal::new(0.0, sigma).unwrap();
    let a = f
        .cross(&if f.x.abs() < 0.9 {
            Vector3::x()
        } else {
            Vector3::y()
        })
        .normalize();
    let b = f.cross(&a);
    (f + a * n.sample(rng) + b * n.sample(rng)).normalize()
}

struct Case {
    truth: RelativePose,
    centre: Vector3<f64>,
    data: Vec<Correspondence>,
}

/// Points 2 to 10 m away in every direction from the first panorama, the
/// second panorama 0.5 to 1.5 m away; outliers are random pairs of bearings,
/// shuffled among the inliers.
fn case(seed: u64, planar: bool) -> Case {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (rotation, centre) = if planar {
        let heading = rng.gen_range(-std::f64::consts::PI..std::f64::consts::PI);
        let az = rng.gen_range(-std::f64::consts::PI..std::f64::consts::PI);
        (
            Rotation3::from_axis_angle(&Vector3::z_axis(), heading),
            Vector3::new(az.cos(), az.sin(), 0.0),
        )
    } else {
        let axis = Unit::new_normalize(unit(&mut rng));
        (
            Rotation3::from_axis_angle(&axis, rng.gen_range(0.0..std::f64::consts::PI)),
            unit(&mut rng),
        )
    };
    let centre = centre * rng.gen_range(0.5..1.5);
    // `rotation` holds the second panorama's axes; points map by its inverse.
    let to_second = rotation.inverse();
    let truth = RelativePose::new(to_second, Unit::new_normalize(-(to_second * centre)));
    let sigma = NOISE_DEG.to_radians();
    let mut data: Vec<Correspondence> = (0..POINTS)
        .map(|i| {
            if i < OUTLIERS {
                return Correspondence::from_vectors(&unit(&mut rng), &unit(&mut rng)).unwrap();
            }
            let x1 = unit(&mut rng) * rng.gen_range(2.0..10.0);
            let x2 = to_second * (x1 - centre);
            let f1 = perturb(&mut rng, &x1.normalize(), sigma);
            let f2 = perturb(&mut rng, &x2.normalize(), sigma);
            Correspondence::from_vectors(&f1, &f2).unwrap()
        })
        .collect();
    for i in (1..data.len()).rev() {
        data.swap(i, rng.gen_range(0..=i));
    }
    Case {
        truth,
        centre,
        data,
    }
}

/// How the consensus is found and finished.
#[derive(Clone, Copy)]
struct Setup {
    ransac: RansacConfig,
    /// Levenberg-Marquardt on the inliers after RANSAC, under this motion.
    refine: Option<Motion>,
}

/// The paper's loop: plain RANSAC, the refit at the end only.
fn plain() -> Setup {
    Setup {
        ransac: RansacConfig::paper(),
        refine: None,
    }
}

/// The defaults: T(1,1) pre-test and local optimisation.
fn defaults() -> Setup {
    Setup {
        ransac: RansacConfig::default(),
        refine: None,
    }
}

/// Worst rotation and translation-direction errors (degrees) of a solver over
/// the trials, and the smallest inlier count; the mean errors go to standard
/// error for the record in docs/localization.md.
fn worst<E>(estimator: &E, planar: bool, setup: Setup) -> (f64, f64, usize)
where
    E: Estimator<Datum = Correspondence, Model = RelativePose>,
{
    let mut worst = (0.0f64, 0.0f64, usize::MAX);
    let mut sum = (0.0, 0.0);
    for trial in 0..TRIALS {
        let c = case(1000 + trial as u64, planar);
        let config = RansacConfig {
            seed: trial as u64,
            ..setup.ransac
        };
        let found = ransac(estimator, &c.data, &config).expect("a model");
        let pose = match setup.refine {
            Some(motion) => {
                let inliers: Vec<Correspondence> =
                    found.inliers.iter().map(|&i| c.data[i]).collect();
                refine(&found.model, &inliers, motion, 20)
            }
            None => found.model,
        };
        let rot = rotation_error(pose.rotation(), c.truth.rotation()).to_degrees();
        let dir = pose.direction_to_second().angle(&c.centre).to_degrees();
        worst = (
            worst.0.max(rot),
            worst.1.max(dir),
            worst.2.min(found.inliers.len()),
        );
        sum = (sum.0 + rot, sum.1 + dir);
    }
    let n = TRIALS as f64;
    eprint!(
        "mean rotation error {:.3} deg, mean direction error {:.3} deg; ",
        sum.0 / n,
        sum.1 / n
    );
    worst
}

fn check(name: &str, result: (f64, f64, usize)) {
    let (rot, dir, inliers) = result;
    eprintln!("{name}: worst rotation error {rot:.3} deg, worst direction error {dir:.3} deg, fewest inliers {inliers}");
    assert!(rot < 0.5, "{name}: rotation error {rot} deg");
    assert!(dir < 2.0, "{name}: translation direction error {dir} deg");
    assert!(inliers >= 80, "{name}: only {inliers} inliers");
}

#[test]
fn eight_point_on_general_motion_plain_ransac() {
    // The paper's method as it is: plain RANSAC, refit at the end.
    check(
        "eight-point, plain RANSAC",
        worst(&EightPoint::default(), false, plain()),
    );
}

#[test]
fn eight_point_on_general_motion() {
    check(
        "eight-point",
        worst(&EightPoint::default(), false, defaults()),
    );
}

#[test]
fn planar_two_point_plain_ransac() {
    check(
        "planar two-point, plain RANSAC",
        worst(&PlanarTwoPoint::default(), true, plain()),
    );
}

#[test]
fn eight_point_with_msac_scoring() {
    check(
        "eight-point MSAC",
        worst(
            &EightPoint::default(),
            false,
            Setup {
                ransac: RansacConfig {
                    scoring: Scoring::Msac,
                    ..RansacConfig::default()
                },
                refine: None,
            },
        ),
    );
}

#[test]
fn planar_two_point_on_planar_motion() {
    check(
        "planar two-point",
        worst(&PlanarTwoPoint::default(), true, defaults()),
    );
}

#[test]
fn planar_linear_on_planar_motion() {
    check(
        "planar linear",
        worst(&PlanarLinear::default(), true, defaults()),
    );
}

#[test]
fn eight_point_on_planar_motion_too() {
    // The general model also covers planar motion (it just does not use it).
    check(
        "eight-point, planar motion",
        worst(&EightPoint::default(), true, defaults()),
    );
}

#[test]
fn eight_point_refined() {
    check(
        "eight-point + LM refinement",
        worst(
            &EightPoint::default(),
            false,
            Setup {
                refine: Some(Motion::General),
                ..defaults()
            },
        ),
    );
}

#[test]
fn planar_two_point_refined() {
    check(
        "planar two-point + LM refinement",
        worst(
            &PlanarTwoPoint::default(),
            true,
            Setup {
                refine: Some(Motion::Planar),
                ..defaults()
            },
        ),
    );
}

#[test]
fn outliers_only_give_no_model_or_a_weak_one() {
    let mut rng = ChaCha8Rng::seed_from_u64(77);
    let data: Vec<Correspondence> = (0..POINTS)
        .map(|_| Correspondence::from_vectors(&unit(&mut rng), &unit(&mut rng)).unwrap())
        .collect();
    let found = ransac(&EightPoint::default(), &data, &RansacConfig::default());
    // Random pairs: a model explains only what the threshold lets in by chance.
    assert!(found.map_or(0, |f| f.inliers.len()) < 40);
}
