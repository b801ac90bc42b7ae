//! What the end-to-end tests share: running the binary, scratch folders, and the
//! check that bad input is one clear error line.
#![allow(dead_code)] // each test file uses its own share of these

use std::path::PathBuf;
use std::process::{Command, Output};

/// The paper's rooms and the `render grid` flags of their grids (those of
/// `scripts/evaluation.sh`; the square room's and the lab's are the bundled
/// maps' grids).
pub const PAPER_ROOMS: [(&str, [&str; 8]); 3] = [
    (
        "square-room",
        [
            "--nx",
            "5",
            "--ny",
            "4",
            "--spacing",
            "0.5",
            "--origin",
            "1.0,0.95",
        ],
    ),
    (
        "robot-lab",
        [
            "--nx",
            "4",
            "--ny",
            "9",
            "--spacing",
            "1.0",
            "--origin",
            "6.25,1.0",
        ],
    ),
    (
        "corridor",
        [
            "--nx",
            "2",
            "--ny",
            "30",
            "--spacing",
            "0.6",
            "--origin",
            "0.8,2.0",
        ],
    ),
];

/// The `render grid` flags of `room`'s grid in [`PAPER_ROOMS`].
pub fn paper_grid(room: &str) -> [&'static str; 8] {
    PAPER_ROOMS
        .iter()
        .find(|r| r.0 == room)
        .unwrap_or_else(|| panic!("{room} is not one of the paper's rooms"))
        .1
}

/// Issue 17's rooms and the `render grid` flags of their documented grids
/// (docs/worlds.md, as `scripts/eval-rooms.sh` renders them).
pub const HARDER_ROOMS: [(&str, [&str; 8]); 4] = [
    (
        "plain-room",
        [
            "--nx",
            "5",
            "--ny",
            "4",
            "--spacing",
            "1.0",
            "--origin",
            "1.0,1.0",
        ],
    ),
    (
        "tiled-hall",
        [
            "--nx",
            "7",
            "--ny",
            "3",
            "--spacing",
            "1.0",
            "--origin",
            "1.0,1.0",
        ],
    ),
    (
        "box-yard",
        [
            "--nx",
            "5",
            "--ny",
            "5",
            "--spacing",
            "1.0",
            "--origin",
            "1.0,1.0",
        ],
    ),
    (
        "office",
        [
            "--nx",
            "6",
            "--ny",
            "3",
            "--spacing",
            "1.0",
            "--origin",
            "1.0,2.0",
        ],
    ),
];

/// Runs `cataglyph` with `args`.
pub fn cataglyph(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_cataglyph"))
        .args(args)
        .output()
        .expect("the binary runs")
}

/// A fresh, empty scratch folder for one test.
pub fn temp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("cataglyph-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Fails the test with the command's error output unless it succeeded.
pub fn ok(o: &Output) {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

/// Runs `args`, which must fail with exactly one error line mentioning `word`
/// and no panic; returns that line.
pub fn one_line_error(args: &[&str], word: &str) -> String {
    let out = cataglyph(args);
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(!out.status.success(), "{args:?} succeeded");
    assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: {err}");
    assert!(
        err.contains(word),
        "{args:?}: '{err}' should mention {word}"
    );
    assert!(!err.contains("panicked"), "{args:?}: {err}");
    err
}

/// Renders a 3 x 3 grid of the square room at 0.5 m (small panoramas, to be
/// quick; centred: place 1_1 is at 2.0, 1.7) into `dir/grid`.
pub fn small_room_grid(dir: &std::path::Path) -> PathBuf {
    let grid = dir.join("grid");
    let o = cataglyph(&[
        "render",
        "grid",
        "--world",
        "square-room",
        "--nx",
        "3",
        "--ny",
        "3",
        "--spacing",
        "0.5",
        "--width",
        "720",
        "--rows",
        "180",
        "--supersample",
        "1",
        "--out",
        grid.to_str().unwrap(),
    ]);
    ok(&o);
    grid
}

/// Runs `map build` of the data set `grid` into `out`, with `extra` arguments.
pub fn map_build(grid: &std::path::Path, out: &std::path::Path, extra: &[&str]) -> Output {
    let mut args = vec![
        "map",
        "build",
        "--dataset",
        grid.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    cataglyph(&args)
}

/// Renders `vardy-lab`'s 480 x 480 mirror ring images on an `nx` x `ny` grid
/// at `spacing` metres from (1.35, 1.2), the corner of its free floor, into
/// `dir/grid`.
pub fn mirror_grid(dir: &std::path::Path, nx: u32, ny: u32, spacing: f64) -> PathBuf {
    let grid = dir.join("grid");
    let (nx, ny, spacing) = (nx.to_string(), ny.to_string(), spacing.to_string());
    ok(&cataglyph(&[
        "render",
        "grid",
        "--world",
        "vardy-lab",
        "--nx",
        &nx,
        "--ny",
        &ny,
        "--spacing",
        &spacing,
        "--origin",
        "1.35,1.2",
        "--mirror",
        "--out",
        grid.to_str().unwrap(),
    ]));
    grid
}

/// The runtime of the tests that drive the loop or a driver in-process.
pub fn runtime() -> tokio::runtime::Runtime {
    tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .unwrap()
}
