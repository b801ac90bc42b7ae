//! Simulated worlds for Cataglyph.
//!
//! [`point_world`] is the simulation of the paper's Section 4.1: a rectangular
//! room whose walls carry feature points, a robot that sees only their bearings,
//! disturbances on every projection (noise, occlusion, extra features), and ALV
//! homing runs from start to goal under the paper's three failure limits.
//! [`experiments`] runs the paper's sweeps over those disturbances.
//! [`render`] paints rooms with real photographs and renders the paper's cameras
//! in them: panoramas, pinhole views on a pan-tilt unit, mirror images, grids.
//! [`robot`] puts a simulated Pioneer with its cameras in those rooms, behind
//! the same traits as the hardware, on a simulated clock.
#![deny(missing_docs)]

pub mod experiments;
pub mod plot;
pub mod point_world;
pub mod render;
pub mod robot;
