//! `cataglyph`: the command line of the Cataglyph navigation stack.

mod ptu;
mod render;
mod robot;
mod sim;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// Visual navigation for mobile robots with panoramic views: invariant features,
/// place signatures and Average Landmark Vector homing.
#[derive(Parser)]
#[command(name = "cataglyph", version, about, propagate_version = true)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Simulations: the paper's point world (Section 4.1).
    #[command(subcommand)]
    Sim(sim::SimCommand),
    /// Images of the textured worlds: panoramas, grids of them, pan-tilt views.
    #[command(subcommand)]
    Render(render::RenderCommand),
    /// The robot: the Pioneer over P2OS, and simulators of it and its pan-tilt unit.
    #[command(subcommand)]
    Robot(robot::RobotCommand),
    /// The PTU-46 pan-tilt unit.
    #[command(subcommand)]
    Ptu(ptu::PtuCommand),
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            use clap::error::ErrorKind;
            if matches!(e.kind(), ErrorKind::DisplayHelp | ErrorKind::DisplayVersion)
                || e.kind() == ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand
            {
                let _ = e.print();
                return if e.kind() == ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand {
                    ExitCode::from(2)
                } else {
                    ExitCode::SUCCESS
                };
            }
            // One line: the error itself, without clap's usage block.
            let text = e.render().to_string();
            eprintln!("{}", text.lines().next().unwrap_or("error: bad arguments"));
            return ExitCode::from(2);
        }
    };
    let result = match cli.command {
        Command::Sim(cmd) => sim::run(cmd),
        Command::Render(cmd) => render::run(cmd),
        Command::Robot(cmd) => robot::run(cmd),
        Command::Ptu(cmd) => ptu::run(cmd),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
