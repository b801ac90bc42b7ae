//! The renderer's geometry, checked against the camera models it claims.
use cataglyph_core::geometry::ImageGeometry;
use cataglyph_core::{Bearing, Gray, Pinhole, Pose2};
use cataglyph_render::world::{Block, Surface};
use cataglyph_render::{presets, Scene, Supersample, TextureSearch, World};
use nalgebra::Vector3;

/// A grey room with one small flat black marker facing the point `look_from`.
fn marker_world(marker: [f64; 3], look_from: [f64; 2], size: f64) -> Scene {
    let grey = |c| Surface::Color { color: c };
    let yaw = (look_from[1] - marker[1])
        .atan2(look_from[0] - marker[0])
        .to_degrees();
    let world = World {
        name: "marker".into(),
        room: cataglyph_render::world::RoomSize {
            width: 6.0,
            length: 5.0,
            height: 3.0,
        },
        walls: cataglyph_render::world::Walls {
            south: grey(0.8),
            east: grey(0.8),
            north: grey(0.8),
            west: grey(0.8),
        },
        floor: grey(0.8),
        ceiling: grey(0.8),
        boxes: vec![Block {
            name: "marker".into(),
            center: [marker[0], marker[1]],
            size: [0.002, size, size],
            z: marker[2] - size / 2.0,
            yaw_deg: yaw,
            sides: grey(0.0),
            top: grey(0.0),
            faces: Default::default(),
        }],
        lighting: cataglyph_render::world::Lighting {
            brightness: 1.0,
            directional: 0.0,
            azimuth_deg: 0.0,
            elevation_deg: 90.0,
        },
        seed: 0,
    };
    Scene::new(&world, &TextureSearch::default()).unwrap()
}

/// Centroid of the darkness (255 - grey, background subtracted) of an image;
/// `wrap` treats columns as circular around the given centre column.
fn dark_centroid(img: &Gray, near: (f64, f64), radius: f64, wrap: bool) -> (f64, f64) {
    let w = img.width();
    let bg = img.get(0, 0).unwrap().max(200) as f64;
    let (mut sx, mut sy, mut s) = (0.0, 0.0, 0.0);
    for (x, y, p) in img.enumerate() {
        let mut dx = x as f64 - near.0;
        if wrap {
            dx -= (dx / w as f64).round() * w as f64;
        }
        let dy = y as f64 - near.1;
        if dx.abs() > radius || dy.abs() > radius {
            continue;
        }
        let m = (bg - p as f64).max(0.0);
        sx += m * (near.0 + dx);
        sy += m * y as f64;
        s += m;
    }
    assert!(s > 0.0, "marker not found near {near:?}");
    (sx / s, sy / s)
}

fn bearing_from(eye: [f64; 3], heading: f64, p: [f64; 3]) -> Bearing {
    let d = Vector3::new(p[0] - eye[0], p[1] - eye[1], p[2] - eye[2]);
    Bearing::from_vector(&d).unwrap().rotated(-heading)
}

#[test]
fn a_point_appears_where_the_panorama_model_says() {
    let geometry = ImageGeometry::cylindrical(1440, 360, 90f64.to_radians());
    let eye = [3.0, 2.5, 1.0];
    for (marker, heading_deg) in [
        ([5.0, 2.5, 1.0], 0.0),
        ([4.5, 3.9, 1.6], 0.0),
        ([1.2, 1.1, 0.5], 30.0),
        ([2.0, 4.3, 1.3], -100.0),
        ([3.6, 0.6, 0.8], 200.0),
    ] {
        let scene = marker_world(marker, [eye[0], eye[1]], 0.08);
        let heading = f64::to_radians(heading_deg);
        let pose = Pose2::new(eye[0], eye[1], heading);
        let img = scene
            .render_panorama(&pose, eye[2], &geometry, Supersample::new(4).unwrap())
            .unwrap();
        let b = bearing_from(eye, heading, marker);
        let want = geometry.bearing_to_pixel(&b).unwrap();
        let got = dark_centroid(&img, want, 25.0, true);
        let dx = (got.0 - want.0).abs();
        assert!(
            dx < 0.5 && (got.1 - want.1).abs() < 0.5,
            "marker {marker:?}: model {want:?}, image {got:?}"
        );
    }
}

#[test]
fn mirror_image_maps_radius_to_elevation() {
    let geometry = ImageGeometry::Mirror {
        width: 480,
        height: 480,
        center_x: 239.5,
        center_y: 239.5,
        inner_radius: 40.0,
        outer_radius: 230.0,
        inner_elevation_deg: -45.0,
        outer_elevation_deg: 30.0,
    };
    let eye = [3.0, 2.5, 1.0];
    for marker in [
        [5.5, 2.5, 1.0],
        [3.0, 4.6, 0.4],
        [1.0, 1.0, 1.5],
        [4.0, 0.4, 0.2],
    ] {
        let scene = marker_world(marker, [eye[0], eye[1]], 0.12);
        let img = scene
            .render_panorama(
                &Pose2::new(eye[0], eye[1], 0.0),
                eye[2],
                &geometry,
                Supersample::new(4).unwrap(),
            )
            .unwrap();
        let b = bearing_from(eye, 0.0, marker);
        let want = geometry.bearing_to_pixel(&b).unwrap();
        let got = dark_centroid(&img, want, 12.0, false);
        let (r_want, r_got) = (
            (want.0 - 239.5).hypot(want.1 - 239.5),
            (got.0 - 239.5).hypot(got.1 - 239.5),
        );
        assert!(
            (r_want - r_got).abs() < 0.5,
            "marker {marker:?}: radius {r_want} by the model, {r_got} in the image"
        );
        assert!(
            (got.0 - want.0).hypot(got.1 - want.1) < 0.7,
            "marker {marker:?}: {want:?} vs {got:?}"
        );
    }
}

fn lab() -> Scene {
    Scene::new(
        &presets::load("robot-lab").unwrap(),
        &TextureSearch::standard(None),
    )
    .unwrap()
}

#[test]
fn heading_rotates_the_panorama_exactly() {
    let scene = lab();
    let g = ImageGeometry::cylindrical(720, 120, 70f64.to_radians());
    let at = |h: f64| {
        scene
            .render_panorama(
                &Pose2::new(7.0, 4.0, h.to_radians()),
                1.0,
                &g,
                Supersample::DEFAULT,
            )
            .unwrap()
    };
    let base = at(0.0);
    for (deg, shift) in [(90.0, 180u32), (-45.0, 630), (180.0, 360)] {
        let turned = at(deg);
        let mut differ = 0;
        for (x, y, p) in turned.enumerate() {
            let q = base.get((x + 720 - shift) % 720, y).unwrap();
            let d = (i16::from(p) - i16::from(q)).abs();
            assert!(d <= 1, "heading {deg}: pixel {x},{y} differs by {d}");
            differ += usize::from(d > 0);
        }
        assert!(
            differ * 1000 < (720 * 120) as usize,
            "heading {deg}: {differ} pixels differ by 1"
        );
    }
}

#[test]
fn pinhole_view_agrees_with_the_panorama() {
    let scene = lab();
    let pose = Pose2::new(7.5, 4.0, 0.4);
    let g = ImageGeometry::cylindrical(2880, 720, 100f64.to_radians());
    let pano = scene
        .render_panorama(&pose, 1.0, &g, Supersample::new(3).unwrap())
        .unwrap();
    let k = Pinhole::from_hfov(320, 240, 60f64.to_radians());
    for (pan_deg, tilt_deg) in [(0.0, 0.0), (75.0, 10.0), (-140.0, -15.0)] {
        let (pan, tilt): (f64, f64) = (f64::to_radians(pan_deg), f64::to_radians(tilt_deg));
        let view = scene
            .render_pinhole(&pose, 1.0, pan, tilt, &k, Supersample::new(3).unwrap())
            .unwrap();
        // Each pinhole pixel's ray, in the robot frame, looked up in the panorama.
        let (sp, cp) = pan.sin_cos();
        let (st, ct) = tilt.sin_cos();
        let fwd = Vector3::new(ct * cp, ct * sp, st);
        let right = Vector3::new(sp, -cp, 0.0);
        let down = fwd.cross(&right);
        let (mut a, mut b) = (Vec::new(), Vec::new());
        for (x, y, p) in view.enumerate() {
            let d = fwd + right * ((x as f64 - k.cx) / k.fx) + down * ((y as f64 - k.cy) / k.fy);
            let (px, py) = g
                .bearing_to_pixel(&Bearing::from_vector(&d).unwrap())
                .unwrap();
            let q = pano
                .get(px.round() as u32 % 2880, py.round() as u32)
                .unwrap();
            a.push(f64::from(p));
            b.push(f64::from(q));
        }
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
        let (ma, mb) = (mean(&a), mean(&b));
        let cov: f64 = a.iter().zip(&b).map(|(x, y)| (x - ma) * (y - mb)).sum();
        let va: f64 = a.iter().map(|x| (x - ma).powi(2)).sum();
        let vb: f64 = b.iter().map(|y| (y - mb).powi(2)).sum();
        let r = cov / (va * vb).sqrt();
        let mad = a.iter().zip(&b).map(|(x, y)| (x - y).abs()).sum::<f64>() / a.len() as f64;
        assert!(
            r > 0.9 && mad < 12.0,
            "pan {pan_deg}, tilt {tilt_deg}: correlation {r:.3}, mean difference {mad:.1}"
        );
    }
}

#[test]
fn rendering_is_deterministic_whatever_the_threads() {
    let scene = lab();
    let g = ImageGeometry::cylindrical(360, 90, 1.2);
    let pose = Pose2::new(6.0, 6.0, 1.0);
    let a = scene
        .render_panorama(&pose, 1.0, &g, Supersample::DEFAULT)
        .unwrap();
    let b = scene
        .render_panorama(&pose, 1.0, &g, Supersample::DEFAULT)
        .unwrap();
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let c = one.install(|| {
        scene
            .render_panorama(&pose, 1.0, &g, Supersample::DEFAULT)
            .unwrap()
    });
    assert_eq!(a.pixels(), b.pixels());
    assert_eq!(a.pixels(), c.pixels());
    // and a fresh load of the same world gives the same bytes
    assert_eq!(
        lab()
            .render_panorama(&pose, 1.0, &g, Supersample::DEFAULT)
            .unwrap()
            .pixels(),
        a.pixels()
    );
}

#[test]
fn bad_poses_and_textures_are_clear_errors() {
    let scene = lab();
    let g = ImageGeometry::cylindrical(36, 9, 1.0);
    let e = scene
        .render_panorama(&Pose2::new(1.0, 1.5, 0.0), 0.5, &g, Supersample::DEFAULT)
        .unwrap_err();
    assert!(e.to_string().contains("inside box 'desk 1'"), "{e}");
    let e = scene
        .render_panorama(&Pose2::new(-1.0, 1.5, 0.0), 1.0, &g, Supersample::DEFAULT)
        .unwrap_err();
    assert!(e.to_string().contains("outside"), "{e}");
    let mut world = presets::load("square-room").unwrap();
    world.walls.south = Surface::Texture {
        texture: "no-such-texture.png".into(),
        scale: 1.0,
        offset: None,
    };
    let e = Scene::new(&world, &TextureSearch::standard(None))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("no-such-texture.png") && e.contains("not found"),
        "{e}"
    );
    assert!(presets::load("kitchen")
        .unwrap_err()
        .to_string()
        .contains("unknown world"));
}

#[test]
fn every_preset_loads_and_renders() {
    for name in presets::NAMES {
        let world = presets::load(name).unwrap();
        let scene = Scene::new(&world, &TextureSearch::standard(None)).unwrap();
        let [w, l, _] = scene.size();
        let img = scene
            .render_panorama(
                &Pose2::new(w / 2.0, l / 2.0 + 0.05, 0.0),
                1.0,
                &ImageGeometry::cylindrical(180, 45, 1.5),
                Supersample::new(1).unwrap(),
            )
            .unwrap();
        let mean =
            img.pixels().iter().map(|&v| f64::from(v)).sum::<f64>() / img.pixels().len() as f64;
        assert!(mean > 20.0 && mean < 235.0, "{name}: mean grey {mean}");
    }
}
