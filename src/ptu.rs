//! `cataglyph ptu`: the PTU-46 pan-tilt unit.

use anyhow::{bail, Result};
use cataglyph_robot::{Ptu46, PtuConfig};
use clap::Subcommand;

#[derive(Subcommand)]
pub enum PtuCommand {
    /// Moves the unit to a pan and tilt and waits until it is there.
    ///
    /// Example: cataglyph ptu goto --port /dev/ttyUSB1 --pan 45 --tilt -10
    #[command(allow_negative_numbers = true)]
    Goto {
        /// Serial device, or a simulator at tcp://HOST:PORT.
        #[arg(long)]
        port: String,
        /// Pan, degrees counter-clockwise.
        #[arg(long)]
        pan: f64,
        /// Tilt, degrees up.
        #[arg(long, default_value_t = 0.0)]
        tilt: f64,
    },
}

pub fn run(cmd: PtuCommand) -> Result<()> {
    let rt = crate::robot::runtime()?;
    match cmd {
        PtuCommand::Goto { port, pan, tilt } => {
            if !pan.is_finite() || !tilt.is_finite() {
                bail!("--pan and --tilt must be numbers of degrees");
            }
            rt.block_on(async {
                let mut ptu = Ptu46::connect(&port, PtuConfig::default()).await?;
                ptu.goto_deg(pan, tilt).await?;
                let (p, t) = ptu.position_deg().await?;
                println!("pan {p:.2} deg, tilt {t:.2} deg");
                Ok(())
            })
        }
    }
}
