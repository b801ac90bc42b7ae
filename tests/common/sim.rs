//! The project's Pioneer simulator for the end-to-end tests of the robot's
//! own path (`--robot tcp://...`): the simulator on a free port, served in
//! the test's process (by a runtime of `common::runtime`) while the
//! binary talks to it.
//!
//! A test file takes it with `#[path = "common/sim.rs"] mod sim;` (the
//! files that need no simulator do not build it).
#![allow(dead_code)] // each test file uses its own share of these

use cataglyph_robot::sim_link::{spawn_tcp, SimHandle};
use cataglyph_robot::sim_pioneer::{PioneerSim, PioneerSimConfig};
use cataglyph_robot::tokio;

/// The Pioneer simulator with `config` listening on a free port of
/// 127.0.0.1 (its address: `tcp://127.0.0.1:PORT`), served by `rt` for as
/// long as both live; `seed` draws its link's faults.
pub fn pioneer_tcp(
    rt: &tokio::runtime::Runtime,
    config: PioneerSimConfig,
    seed: u64,
) -> SimHandle<PioneerSim> {
    rt.block_on(async {
        let robot = PioneerSim::new(config).expect("a valid simulator configuration");
        spawn_tcp(robot, "127.0.0.1:0", seed).await.unwrap()
    })
}
