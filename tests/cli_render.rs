//! End to end: `cataglyph render` as a user runs it.
mod common;

use common::{cataglyph, one_line_error, temp};

#[test]
fn panorama_writes_the_image_and_its_geometry() {
    let dir = temp("pano");
    let out = dir.join("p.png");
    let o = cataglyph(&[
        "render",
        "panorama",
        "--world",
        "corridor",
        "--at",
        "1.1,5,90",
        "--width",
        "360",
        "--rows",
        "90",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let img = image::open(&out).unwrap();
    assert_eq!((img.width(), img.height()), (360, 90));
    let geo: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("p.json")).unwrap()).unwrap();
    assert_eq!(geo["geometry"]["kind"], "cylindrical");
    assert_eq!(geo["geometry"]["width"], 360);
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn views_write_k_and_the_pans() {
    let dir = temp("views");
    let o = cataglyph(&[
        "render",
        "views",
        "--world",
        "robot-lab",
        "--at",
        "7,3",
        "--pans",
        "0:40:20",
        "--fov",
        "60",
        "--size",
        "64x48",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("views.json")).unwrap()).unwrap();
    let views = v["views"].as_array().unwrap();
    assert_eq!(views.len(), 3);
    assert_eq!(views[2]["pan_deg"], 40.0);
    let fx = v["K"][0][0].as_f64().unwrap();
    assert!((fx - 32.0 / (30f64.to_radians().tan())).abs() < 1e-9);
    assert!(dir.join(views[1]["file"].as_str().unwrap()).is_file());
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn grid_of_mirror_images_is_a_data_set() {
    let dir = temp("grid");
    let o = cataglyph(&[
        "render",
        "grid",
        "--world",
        "vardy-lab-dim",
        "--nx",
        "2",
        "--ny",
        "2",
        "--spacing",
        "0.3",
        "--mirror",
        "--mirror-size",
        "96",
        "--threads",
        "1",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let info: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("dataset.json")).unwrap()).unwrap();
    assert_eq!(info["geometry"]["kind"], "mirror");
    let csv = std::fs::read_to_string(dir.join("database_entries.csv")).unwrap();
    assert!(csv.starts_with("X [mm], Y [mm], Z [mm], Heading [degrees], Filename"));
    assert_eq!(csv.lines().count(), 5);
    assert!(csv.contains("1350, 1200, 1000, 0, 0_0.png"), "{csv}");
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn bad_input_is_one_clear_line() {
    let dir = temp("bad");
    let world = dir.join("w.json");
    std::fs::write(
        &world,
        r#"{"name": "w", "room": {"width": 3, "length": 3, "height": 2},
            "walls": {"south": {"texture": "missing.png", "scale": 1}, "east": {"color": 0.5},
                      "north": {"color": 0.5}, "west": {"color": 0.5}},
            "floor": {"color": 0.2}, "ceiling": {"color": 0.8}}"#,
    )
    .unwrap();
    let out = dir.join("x.png");
    let out = out.to_str().unwrap();
    let cases: &[(&[&str], &str)] = &[
        (
            &[
                "render", "panorama", "--world", "kitchen", "--at", "1,1", "--out", out,
            ],
            "unknown world",
        ),
        (
            &[
                "render",
                "panorama",
                "--world",
                world.to_str().unwrap(),
                "--at",
                "1,1",
                "--out",
                out,
            ],
            "missing.png",
        ),
        (
            &[
                "render",
                "panorama",
                "--world",
                "robot-lab",
                "--at",
                "1,1.5",
                "--camera-height",
                "0.5",
                "--out",
                out,
            ],
            "inside box",
        ),
        (
            &[
                "render",
                "panorama",
                "--world",
                "robot-lab",
                "--at",
                "20,1",
                "--out",
                out,
            ],
            "outside",
        ),
        (
            &[
                "render",
                "panorama",
                "--world",
                "robot-lab",
                "--at",
                "1;1",
                "--out",
                out,
            ],
            "X,Y",
        ),
        (
            &[
                "render",
                "panorama",
                "--world",
                "robot-lab",
                "--at",
                "7,3",
                "--vfov",
                "190",
                "--out",
                out,
            ],
            "vfov",
        ),
        (
            &[
                "render",
                "panorama",
                "--world",
                "robot-lab",
                "--at",
                "7,3",
                "--supersample",
                "0",
                "--out",
                out,
            ],
            "supersampling",
        ),
        (
            &[
                "render",
                "panorama",
                "--world",
                "robot-lab",
                "--at",
                "7,3",
                "--width",
                "0",
                "--out",
                out,
            ],
            "empty",
        ),
        (
            &[
                "render",
                "views",
                "--world",
                "robot-lab",
                "--at",
                "7,3",
                "--pans",
                "0:10:0",
                "--fov",
                "60",
                "--size",
                "8x8",
                "--out",
                out,
            ],
            "STEP",
        ),
        (
            &[
                "render",
                "views",
                "--world",
                "robot-lab",
                "--at",
                "7,3",
                "--pans",
                "0:10:5",
                "--fov",
                "60",
                "--size",
                "8by8",
                "--out",
                out,
            ],
            "WxH",
        ),
        (
            &[
                "render",
                "grid",
                "--world",
                "robot-lab",
                "--nx",
                "0",
                "--ny",
                "2",
                "--spacing",
                "1",
                "--out",
                out,
            ],
            "no place",
        ),
        (
            &[
                "render",
                "grid",
                "--world",
                "robot-lab",
                "--nx",
                "3",
                "--ny",
                "3",
                "--spacing",
                "1",
                "--threads",
                "0",
                "--out",
                out,
            ],
            "threads",
        ),
    ];
    for (args, word) in cases {
        one_line_error(args, word);
    }
    assert!(!dir.join("x.png").exists());
    std::fs::remove_dir_all(dir).unwrap();
}

/// Issue 17's presets and their `-changed` variants: each loads, renders
/// its documented grid (docs/worlds.md) with every place clear of walls and
/// boxes by more than the robot's radius and joined to the others
/// (`--strict`), but for the box yard's middle place, which its blocks wall
/// in, and each variant differs from its room in its boxes and its light.
#[test]
fn the_harder_rooms_render_their_grids_but_the_walled_in_place() {
    let dir = temp("harder-rooms");
    for (name, grid) in common::HARDER_ROOMS {
        for world in [name.to_string(), format!("{name}-changed")] {
            let out = dir.join(&world);
            let mut args = vec!["render", "grid", "--world", world.as_str()];
            args.extend(grid);
            args.extend([
                "--width",
                "72",
                "--rows",
                "18",
                "--supersample",
                "1",
                "--strict",
                "--out",
                out.to_str().unwrap(),
            ]);
            let o = cataglyph(&args);
            let err = String::from_utf8_lossy(&o.stderr);
            if world == "box-yard" {
                // Its ways out pass between blocks 0.51 m apart, narrower
                // than the robot and the room the avoidance keeps.
                assert!(!o.status.success());
                assert!(
                    err.contains("1 of the grid's places are unreachable")
                        && err.contains("place 2_2 at (3.00, 3.00) is walled in"),
                    "{err}"
                );
                assert!(!out.exists(), "refused before the first image");
            } else {
                assert!(o.status.success(), "{world}: {err}");
                assert!(!err.contains("warning"), "{world}: {err}");
            }
        }
        let base = cataglyph_render::presets::load(name).unwrap();
        let changed = cataglyph_render::presets::load(&format!("{name}-changed")).unwrap();
        assert_eq!(
            changed.boxes.len(),
            base.boxes.len() + 1,
            "{name}: a box dropped"
        );
        let moved = base
            .boxes
            .iter()
            .zip(&changed.boxes)
            .filter(|(a, b)| a.center != b.center)
            .count();
        assert!(moved >= 1, "{name}: a box moved");
        assert_ne!(
            format!("{:?}", base.lighting),
            format!("{:?}", changed.lighting),
            "{name}: the light changed"
        );
    }
}
