//! A panorama sweep on the simulated robot: the PTU-46 simulator pans, the
//! simulated Pioneer turns for the view the unit cannot reach, and a camera
//! stand-in records where the unit really pointed at each capture.
mod common;

use std::time::Duration;

use cataglyph_core::angle::wrap_pi;
use cataglyph_robot::sim_link::{spawn_pty, SimHandle};
use cataglyph_robot::sim_pioneer::{PioneerSim, PioneerSimConfig};
use cataglyph_robot::sim_ptu::{PtuSim, PtuSimConfig};
use cataglyph_robot::{BoxFuture, Camera, Frame, MobileBase, Ptu46, PtuConfig};
use cataglyph_robot_api::acquisition::{sweep, SweepPlan};
use cataglyph_robot_api::DeviceResult;
use common::{connect, pioneer_on, Wire};

/// Records, as its one pixel, nothing of interest; what matters is the true
/// direction at the moment of capture, kept beside the frame.
struct TruthCamera<'a> {
    ptu: &'a SimHandle<PtuSim>,
    robot: &'a SimHandle<PioneerSim>,
    res_rad: f64,
    seen: Vec<f64>,
}

impl Camera for TruthCamera<'_> {
    fn capture(&mut self) -> BoxFuture<'_, DeviceResult<Frame>> {
        Box::pin(async move {
            let (pan, _) = self.ptu.with(|d| d.position());
            let heading = self.robot.with(|d| d.truth().heading);
            self.seen.push(wrap_pi(heading + pan * self.res_rad));
            Ok(Frame {
                width: 1,
                height: 1,
                channels: 1,
                data: vec![self.seen.len() as u8],
                sequence: self.seen.len() as u64 - 1,
            })
        })
    }
}

#[tokio::test]
async fn a_sweep_turns_the_robot_for_what_the_unit_cannot_reach() {
    let robot_sim = pioneer_on(Wire::Tcp, PioneerSimConfig::default(), 31).await;
    let ptu_sim = spawn_pty(PtuSim::new(PtuSimConfig::default()), 32).unwrap();
    let robot = connect(&robot_sim).await;
    robot.next_state().await.unwrap();
    let mut ptu = Ptu46::connect(ptu_sim.address(), PtuConfig::default())
        .await
        .unwrap();
    ptu.set_speed_deg(140.0, 60.0).await.unwrap();
    let mut cam = TruthCamera {
        ptu: &ptu_sim,
        robot: &robot_sim,
        res_rad: (185.1428f64 / 3600.0).to_radians(),
        seen: Vec::new(),
    };
    let plan = SweepPlan {
        views: 12,
        settle: Duration::from_millis(20),
        ..SweepPlan::default()
    };
    let start = robot_sim.with(|d| d.truth().heading);
    let s = sweep(&mut ptu, &mut cam, Some(&robot as &dyn MobileBase), &plan)
        .await
        .unwrap();
    assert_eq!(s.frames.len(), 12);
    assert_eq!(s.robot_turns.len(), 1, "one turn for the view behind");
    assert!(s.start_compass.is_some());
    for (k, f) in s.frames.iter().enumerate() {
        let truth = wrap_pi(cam.seen[k] - start);
        // The recorded azimuth is where the camera really looked, to a degree.
        assert!(
            wrap_pi(f.azimuth - truth).abs() < 1f64.to_radians(),
            "{k}: {} vs {truth}",
            f.azimuth
        );
        assert_eq!(f.frame.sequence, k as u64);
    }
    let mut az: Vec<i64> = s
        .frames
        .iter()
        .map(|f| (f.azimuth.to_degrees().round() as i64).rem_euclid(360))
        .collect();
    az.sort();
    let expect: Vec<i64> = (0..12).map(|k| k * 30).collect();
    for (a, e) in az.iter().zip(&expect) {
        assert!((a - e).abs() <= 1, "{az:?}");
    }
    // And back to the start heading.
    let end = robot_sim.with(|d| d.truth().heading);
    assert!(
        wrap_pi(end - start).abs() < 2f64.to_radians(),
        "ended at {end}"
    );
    robot.shutdown().await.unwrap();
}

#[tokio::test]
async fn without_a_base_the_unit_must_reach_every_view() {
    let ptu_sim = spawn_pty(PtuSim::new(PtuSimConfig::default()), 33).unwrap();
    let robot_sim = pioneer_on(Wire::Tcp, PioneerSimConfig::default(), 34).await;
    let mut ptu = Ptu46::connect(ptu_sim.address(), PtuConfig::default())
        .await
        .unwrap();
    let mut cam = TruthCamera {
        ptu: &ptu_sim,
        robot: &robot_sim,
        res_rad: 0.0,
        seen: Vec::new(),
    };
    let e = sweep(&mut ptu, &mut cam, None, &SweepPlan::default())
        .await
        .err()
        .unwrap();
    assert!(e.to_string().contains("no base"), "{e}");
    // Four views fit the unit's range: no base needed.
    let plan = SweepPlan {
        views: 4,
        settle: Duration::ZERO,
        ..SweepPlan::default()
    };
    // 180 degrees is out of reach, so four views still need a turn...
    assert!(sweep(&mut ptu, &mut cam, None, &plan).await.is_err());
    // ...but three (0, 120, -120) do not.
    let plan = SweepPlan { views: 3, ..plan };
    let s = sweep(&mut ptu, &mut cam, None, &plan).await.unwrap();
    assert_eq!(s.frames.len(), 3);
    assert!(s.robot_turns.is_empty());
}
