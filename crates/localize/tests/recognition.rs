//! Place recognition in a synthetic world (issue 6, item 3): a grid of map
//! places, queries at off-grid positions and headings with changed descriptors
//! (a lighting change: gain, offset and noise) and 0.2 degree bearing noise.
//! The top hypothesis must be the nearest map place or one adjacent to it for
//! at least 95 % of queries, with every model and with the vocabulary
//! shortlist; the heading and the direction towards the place must be right.
//!
//! This is the synthetic stand-in for the rendered-data test of the issue,
//! which needs the renderer and the feature detector.
use cataglyph_core::angle::angular_difference;
use cataglyph_core::{Bearing, Descriptor, Feature, PlaceId, Pose2, Signature};
use cataglyph_localize::vocabulary::VocabularyConfig;
use cataglyph_localize::{stability_marks, GeometryModel, PlaceRecognizer, RecognizerConfig};
use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

const GRID: usize = 5;
const SPACING: f64 = 2.0;
const CAMERA_HEIGHT: f64 = 1.0;
/// Landmarks farther than this are not seen (so near places share more).
const RANGE: f64 = 4.0;

struct World {
    points: Vec<Vector3<f64>>,
    descriptors: Vec<Vec<f32>>,
}

fn world(seed: u64) -> World {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let extent = (GRID - 1) as f64 * SPACING;
    let points: Vec<Vector3<f64>> = (0..2000)
        .map(|_| {
            Vector3::new(
                rng.gen_range(-2.0..extent + 2.0),
                rng.gen_range(-2.0..extent + 2.0),
                rng.gen_range(0.0..2.5),
            )
        })
        .collect();
    let descriptors = points
        .iter()
        .map(|_| (0..128).map(|_| f32::from(rng.gen::<u8>())).collect())
        .collect();
    World {
        points,
        descriptors,
    }
}

/// The features seen from a pose: bearings in the robot's frame, descriptors
/// through `look` (the lighting of the moment).
fn observe(
    w: &World,
    pose: &Pose2,
    rng: &mut ChaCha8Rng,
    look: impl Fn(&[f32], &mut ChaCha8Rng) -> Vec<f32>,
    bearing_noise: f64,
) -> Vec<Feature> {
    let noise = Normal::new(0.0, bearing_noise.max(1e-12)).unwrap();
    let eye = Vector3::new(pose.x, pose.y, CAMERA_HEIGHT);
    w.points
        .iter()
        .zip(&w.descriptors)
        .filter(|(p, _)| (*p - eye).xy().norm() < RANGE && (*p - eye).xy().norm() > 0.3)
        .map(|(p, d)| {
            let v = p - eye;
            let world_bearing = Bearing::from_vector(&v).unwrap();
            Feature {
                bearing: Bearing::new(
                    world_bearing.azimuth - pose.heading + noise.sample(rng),
                    world_bearing.elevation + noise.sample(rng),
                ),
                scale: 0.0,
                strength: None,
                descriptor: Some(Descriptor(look(d, rng))),
            }
        })
        .collect()
}

fn grid_pose(i: usize) -> Pose2 {
    Pose2::new(
        (i % GRID) as f64 * SPACING,
        (i / GRID) as f64 * SPACING,
        0.0,
    )
}

fn map(w: &World) -> Vec<Signature> {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    (0..GRID * GRID)
        .map(|i| {
            let features = observe(w, &grid_pose(i), &mut rng, |d, _| d.to_vec(), 0.0);
            Signature::new(
                PlaceId(i as u32),
                format!("{}_{}", i % GRID, i / GRID),
                features,
            )
        })
        .collect()
}

/// Another lighting: gain, offset and noise on every descriptor value; 30 %
/// of the landmarks lost, 100 strangers added.
fn relit(d: &[f32], rng: &mut ChaCha8Rng) -> Vec<f32> {
    let n = Normal::new(0.0, 6.0).unwrap();
    d.iter()
        .map(|v| {
            (v * 0.85 + 12.0 + n.sample(rng) as f32)
                .round()
                .clamp(0.0, 255.0)
        })
        .collect()
}

fn query(w: &World, pose: &Pose2, rng: &mut ChaCha8Rng) -> Vec<Feature> {
    let mut f: Vec<Feature> = observe(w, pose, rng, relit, 0.2f64.to_radians())
        .into_iter()
        .filter(|_| rng.gen_bool(0.7))
        .collect();
    f.extend(strangers(rng, 100));
    f
}

/// `n` features of nothing in the world: random bearings and descriptors.
fn strangers(rng: &mut ChaCha8Rng, n: usize) -> Vec<Feature> {
    (0..n)
        .map(|_| Feature {
            bearing: Bearing::new(
                rng.gen_range(0.0..std::f64::consts::TAU),
                rng.gen_range(-0.5..0.5),
            ),
            scale: 0.0,
            strength: None,
            descriptor: Some(Descriptor(
                (0..128).map(|_| f32::from(rng.gen::<u8>())).collect(),
            )),
        })
        .collect()
}

#[test]
fn features_seen_again_from_a_neighbour_are_stable_and_strangers_are_not() {
    let w = world(7);
    let mut places = map(&w);
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    // Place 6, (2, 2) m, inside the grid, gets 100 strangers of its own.
    let n = places[6].features.len();
    places[6].features.extend(strangers(&mut rng, 100));
    let r = PlaceRecognizer::new(&places, RecognizerConfig::default()).unwrap();
    // Against place 7, 2 m east: what it sees again is what both see.
    let seen = r.reseen(&places[6].features, PlaceId(7)).unwrap();
    let theirs: Vec<&Descriptor> = places[7]
        .features
        .iter()
        .filter_map(|f| f.descriptor.as_ref())
        .collect();
    let shared: Vec<usize> = (0..n)
        .filter(|&i| theirs.contains(&places[6].features[i].descriptor.as_ref().unwrap()))
        .collect();
    assert!(seen.iter().all(|i| shared.contains(i)), "{seen:?}");
    assert!(
        seen.len() * 10 >= shared.len() * 8,
        "{} of {} shared",
        seen.len(),
        shared.len()
    );
    assert_eq!(
        r.reseen(&places[6].features, PlaceId(99)).unwrap(),
        Vec::<usize>::new()
    );

    // Marks over the grid's four-neighbours.
    let g = GRID as u32;
    let edges: Vec<(PlaceId, PlaceId)> = (0..g * g)
        .flat_map(|i| {
            let east = (i % g + 1 < g).then(|| (PlaceId(i), PlaceId(i + 1)));
            let north = (i / g + 1 < g).then(|| (PlaceId(i), PlaceId(i + g)));
            east.into_iter().chain(north)
        })
        .collect();
    let list: Vec<(PlaceId, &[Feature])> = places
        .iter()
        .map(|p| (p.id, p.features.as_slice()))
        .collect();
    let marks = stability_marks(&r, &list, &edges, 1).unwrap();
    let six = &marks[6];
    assert_eq!(six.len(), n + 100);
    assert!(six[n..].iter().all(|&m| !m), "a stranger was marked stable");
    let stable = six[..n].iter().filter(|&&m| m).count();
    assert!(stable * 2 > n, "{stable} of {n} landmarks stable");
    // Seen again by two neighbours: fewer.
    let twice = stability_marks(&r, &list, &edges, 2).unwrap();
    let stable_twice = twice[6].iter().filter(|&&m| m).count();
    assert!(stable_twice <= stable && stable_twice > 0, "{stable_twice}");
}

/// Fraction of queries whose top place is the nearest or a grid neighbour of
/// it, and the worst heading and direction errors (degrees) on those.
fn run(recognizer: &PlaceRecognizer, w: &World, queries: usize) -> (f64, f64, f64) {
    let mut rng = ChaCha8Rng::seed_from_u64(99);
    let extent = (GRID - 1) as f64 * SPACING;
    let (mut good, mut worst_heading, mut worst_direction) = (0, 0.0f64, 0.0f64);
    for _ in 0..queries {
        let pose = Pose2::new(
            rng.gen_range(0.0..extent),
            rng.gen_range(0.0..extent),
            rng.gen_range(-3.1..3.1),
        );
        let result = recognizer.localize(&query(w, &pose, &mut rng)).unwrap();
        let Some(best) = result.best() else { continue };
        let nearest = (0..GRID * GRID)
            .min_by(|&a, &b| {
                pose.distance_to(&grid_pose(a))
                    .total_cmp(&pose.distance_to(&grid_pose(b)))
            })
            .unwrap();
        let place = grid_pose(best.place.0 as usize);
        let steps = place.distance_to(&grid_pose(nearest)) / SPACING;
        if steps < 1.01 {
            good += 1;
        }
        // The place was recorded facing world x: relative heading -robot heading.
        worst_heading = worst_heading
            .max(angular_difference(best.heading, place.heading - pose.heading).to_degrees());
        if pose.distance_to(&place) > 0.5 {
            let local = pose.to_local(&place.position());
            let truth = local.y.atan2(local.x);
            worst_direction =
                worst_direction.max(angular_difference(best.direction, truth).to_degrees());
        }
        assert!((result.hypotheses.iter().map(|h| h.probability).sum::<f64>() - 1.0).abs() < 1e-9);
        assert!(result
            .hypotheses
            .windows(2)
            .all(|p| p[0].inliers >= p[1].inliers));
    }
    (good as f64 / queries as f64, worst_heading, worst_direction)
}

fn check(name: &str, model: GeometryModel, vocabulary: bool) {
    let config = RecognizerConfig {
        model,
        shortlist: vocabulary.then_some(8),
        ..RecognizerConfig::default()
    };
    check_config(name, config, vocabulary);
}

fn check_config(name: &str, config: RecognizerConfig, vocabulary: bool) {
    let w = world(7);
    let mut recognizer = PlaceRecognizer::new(map(&w), config).unwrap();
    if vocabulary {
        let v = recognizer
            .train_vocabulary(&VocabularyConfig {
                depth: 3,
                ..VocabularyConfig::default()
            })
            .unwrap();
        recognizer = recognizer.with_vocabulary(v).unwrap();
    }
    let (rate, heading, direction) = run(&recognizer, &w, 40);
    eprintln!("{name}: {:.1} % nearest or adjacent; worst heading error {heading:.2} deg, worst direction error {direction:.2} deg", rate * 100.0);
    assert!(rate >= 0.95, "{name}: {rate}");
    assert!(heading < 2.0, "{name}: heading error {heading}");
    assert!(direction < 10.0, "{name}: direction error {direction}");
}

#[test]
fn the_papers_method_as_it_stands() {
    // Every place, eight-point in plain RANSAC, linear refit only.
    check_config("paper", RecognizerConfig::paper(), false);
}

#[test]
fn eight_point_every_place() {
    check("eight-point, every place", GeometryModel::EightPoint, false);
}

#[test]
fn planar_two_point_every_place() {
    check(
        "planar two-point, every place",
        GeometryModel::PlanarTwoPoint,
        false,
    );
}

#[test]
fn eight_point_with_the_vocabulary_shortlist() {
    check(
        "eight-point, vocabulary top 8",
        GeometryModel::EightPoint,
        true,
    );
}

#[test]
fn a_query_at_a_map_place_is_unambiguous_and_bad_queries_are_errors() {
    let w = world(7);
    let signatures = map(&w);
    let recognizer = PlaceRecognizer::new(&signatures, RecognizerConfig::default()).unwrap();
    // At the place itself, facing another way: no baseline, so the direction is
    // undefined and the parallax says so, but the heading is exact.
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let at = Pose2::new(grid_pose(12).x, grid_pose(12).y, 1.0);
    let result = recognizer.localize(&query(&w, &at, &mut rng)).unwrap();
    let best = result.best().unwrap();
    assert_eq!(best.place, PlaceId(12));
    assert!(!result.ambiguous);
    assert!(best.probability > result.hypotheses[1].probability);
    assert!(angular_difference(best.heading, -1.0).to_degrees() < 1.0);
    assert!(
        best.parallax.to_degrees() < 1.0,
        "{}",
        best.parallax.to_degrees()
    );
    // Away from it the parallax is clear.
    let away = Pose2::new(grid_pose(12).x + 0.9, grid_pose(12).y + 0.3, 1.0);
    let result = recognizer.localize(&query(&w, &away, &mut rng)).unwrap();
    assert!(result.best().unwrap().parallax.to_degrees() > 3.0);
    // No descriptors: no hypothesis; another descriptor length: an error.
    let bare: Vec<Feature> = signatures[0]
        .features
        .iter()
        .map(|f| Feature::at(f.bearing))
        .collect();
    assert!(recognizer.localize(&bare).unwrap().hypotheses.is_empty());
    let mut short = signatures[0].features.clone();
    short[0].descriptor = Some(Descriptor(vec![1.0; 64]));
    assert!(recognizer.localize(&short).is_err());
    // Two places with one id, or no place.
    let twice = vec![signatures[0].clone(), signatures[0].clone()];
    assert!(PlaceRecognizer::new(&twice, RecognizerConfig::default()).is_err());
    assert!(PlaceRecognizer::new(Vec::<Signature>::new(), RecognizerConfig::default()).is_err());
}

#[test]
fn two_identical_places_are_ambiguous() {
    let w = world(7);
    let mut signatures = map(&w);
    let copy = Signature::new(PlaceId(100), "copy", signatures[6].features.clone());
    signatures.push(copy);
    let recognizer = PlaceRecognizer::new(&signatures, RecognizerConfig::default()).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let result = recognizer
        .localize(&query(&w, &grid_pose(6), &mut rng))
        .unwrap();
    assert!(result.ambiguous);
    let top: Vec<PlaceId> = result.hypotheses[..2].iter().map(|h| h.place).collect();
    assert!(
        top.contains(&PlaceId(6)) && top.contains(&PlaceId(100)),
        "{top:?}"
    );
}

#[test]
fn localising_among_a_few_places_ranks_only_those() {
    let w = world(7);
    let signatures = map(&w);
    let recognizer = PlaceRecognizer::new(&signatures, RecognizerConfig::default()).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(6);
    let features = query(&w, &grid_pose(12), &mut rng);
    // The place itself among its neighbours: on top.
    let among = recognizer
        .localize_among(
            &features,
            &[
                PlaceId(7),
                PlaceId(11),
                PlaceId(12),
                PlaceId(13),
                PlaceId(17),
            ],
        )
        .unwrap();
    assert_eq!(among.best().unwrap().place, PlaceId(12));
    assert!(among
        .hypotheses
        .iter()
        .all(|h| [7, 11, 12, 13, 17].map(PlaceId).contains(&h.place)));
    // Without the place: another one of those asked, or none; never place 12.
    let without = recognizer
        .localize_among(&features, &[PlaceId(0), PlaceId(24), PlaceId(999)])
        .unwrap();
    assert!(without
        .hypotheses
        .iter()
        .all(|h| [0, 24].map(PlaceId).contains(&h.place)));
    assert!(recognizer
        .localize_among(&features, &[])
        .unwrap()
        .hypotheses
        .is_empty());
}

#[test]
fn the_inliers_are_the_shared_landmarks_the_geometry_explains() {
    use cataglyph_localize::LandmarkSource;
    let w = world(8);
    let signatures = map(&w);
    let recognizer = PlaceRecognizer::new(&signatures, RecognizerConfig::default()).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    let features = query(&w, &grid_pose(12), &mut rng);
    let matches = recognizer
        .shared_landmarks(&features, PlaceId(13), LandmarkSource::Matches)
        .unwrap();
    let inliers = recognizer
        .shared_landmarks(&features, PlaceId(13), LandmarkSource::Inliers)
        .unwrap();
    let verified = recognizer
        .localize_among(&features, &[PlaceId(13)])
        .unwrap();
    let h = verified.best().unwrap();
    // The inliers are the hypothesis's, each one of the matches.
    assert_eq!(inliers.len(), h.inliers);
    assert_eq!(inliers, h.landmarks);
    assert!(!inliers.is_empty() && inliers.len() <= matches.len());
    assert!(inliers.iter().all(|p| matches.contains(p)));
    // An unknown place shares nothing, either way.
    for source in [LandmarkSource::Matches, LandmarkSource::Inliers] {
        assert!(recognizer
            .shared_landmarks(&features, PlaceId(999), source)
            .unwrap()
            .is_empty());
    }
    assert_eq!("inliers".parse(), Ok(LandmarkSource::Inliers));
    assert!("all".parse::<LandmarkSource>().is_err());
}

/// Issue 17's arrival evidence: at a place its inliers come from every side
/// and show no parallax even at the fifth nearest the robot; when only one
/// side of the place is seen again (repeating texture that matched a copy
/// of itself, the rest of the view new), the other sides are unmatched.
#[test]
fn the_inliers_at_a_place_cover_it_and_a_copy_of_one_side_does_not() {
    use cataglyph_localize::SECTORS;
    let w = world(9);
    let signatures = map(&w);
    let recognizer = PlaceRecognizer::new(&signatures, RecognizerConfig::default()).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let here = grid_pose(12);
    let at = recognizer.localize(&query(&w, &here, &mut rng)).unwrap();
    let best = at.best().unwrap();
    assert_eq!(best.place, PlaceId(12));
    assert_eq!(
        best.coverage.textured as usize, SECTORS,
        "{:?}",
        best.coverage
    );
    assert_eq!(best.coverage.unmatched(), 0, "{:?}", best.coverage);
    assert!(best.parallax <= best.parallax_upper);
    assert!(
        best.parallax_upper.to_degrees() < 1.0,
        "{}",
        best.parallax_upper.to_degrees()
    );
    // Away from it the nearest landmarks show the most parallax.
    let away = Pose2::new(here.x + 0.9, here.y + 0.3, 0.0);
    let best = recognizer.localize(&query(&w, &away, &mut rng)).unwrap();
    let best = best.best().unwrap();
    assert!(best.parallax_upper > best.parallax && best.parallax_upper.to_degrees() > 3.0);
    // Only the half of the view ahead (azimuth 0 to 180 degrees) seen as at
    // the place, the other half strangers.
    let mut half: Vec<Feature> = query(&w, &here, &mut rng)
        .into_iter()
        .filter(|f| f.bearing.azimuth < std::f64::consts::PI)
        .collect();
    half.extend((0..200).map(|_| Feature {
        bearing: Bearing::new(
            rng.gen_range(std::f64::consts::PI..std::f64::consts::TAU),
            rng.gen_range(-0.5..0.5),
        ),
        scale: 0.0,
        strength: None,
        descriptor: Some(Descriptor(
            (0..128).map(|_| f32::from(rng.gen::<u8>())).collect(),
        )),
    }));
    let h = recognizer
        .localize_among(&half, &[PlaceId(12)])
        .unwrap()
        .best()
        .cloned()
        .unwrap();
    assert!(h.parallax.to_degrees() < 1.0, "{}", h.parallax.to_degrees());
    assert!(h.coverage.unmatched() >= 3, "{:?}", h.coverage);
}

#[test]
fn every_model_is_named_on_the_command_line() {
    for m in GeometryModel::ALL {
        assert_eq!(m.to_string().parse::<GeometryModel>(), Ok(m));
    }
    assert_eq!("planar".parse(), Ok(GeometryModel::PlanarTwoPoint));
    let err = "five-point".parse::<GeometryModel>().unwrap_err();
    assert!(err.contains("eight-point"), "{err}");
}
