//! `cataglyph`: the command line of the Cataglyph navigation stack.

mod catchment;
mod compass;
mod eval;
mod features;
mod localize;
mod log;
mod map;
mod nav_eval;
mod navigate;
mod panorama;
mod plan;
mod ptu;
mod record;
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
    /// Place-signature maps: build one from a data set, what one holds, its export as JSON.
    #[command(subcommand)]
    Map(map::MapCommand),
    /// Images of the textured worlds: panoramas, grids of them, pan-tilt views.
    #[command(subcommand)]
    Render(render::RenderCommand),
    /// The invariant features (MSER, DoG) of one image, as bearings.
    Features(features::FeaturesArgs),
    /// Global localisation: the places of a map a panorama was taken at.
    ///
    /// The panorama's features (with the detector and parameters the map was
    /// built with) are matched against the places and verified by the
    /// essential matrix. An empty list, exit status 0, means "not localised";
    /// errors exit non-zero.
    ///
    /// Example: cataglyph localize --map maps/robot-lab.sqlite --panorama pano.png --json
    Localize(localize::LocalizeArgs),
    /// The shortest route of places between two places of a map.
    ///
    /// Example: cataglyph plan --map maps/lab.sqlite --from 0_0 --to '#17' --json
    Plan(plan::PlanArgs),
    /// Navigate: localise in a map, plan a path of places, home node to node
    /// (simulated robot, protocol simulators, or the robot).
    ///
    /// Example: cataglyph navigate --map maps/robot-lab.sqlite --goal 3_8 --start 6.25,1.0,0 --plot nav.svg
    Navigate(Box<navigate::NavigateArgs>),
    /// Evaluations on data sets, as in the paper.
    #[command(subcommand)]
    Eval(eval::EvalCommand),
    /// The robot: the Pioneer over P2OS, and simulators of it and its pan-tilt unit.
    #[command(subcommand)]
    Robot(robot::RobotCommand),
    /// The PTU-46 pan-tilt unit.
    #[command(subcommand)]
    Ptu(ptu::PtuCommand),
    /// Panoramas: stitch a rotating camera's images, unwrap mirror images.
    #[command(subcommand)]
    Panorama(panorama::PanoramaCommand),
    /// Logs of runs (MCAP, from `navigate --record`): what one holds, its
    /// navigation plot, its panoramas.
    #[command(subcommand)]
    Log(log::LogCommand),
}

fn main() -> ExitCode {
    // Structured events (the navigation loop's, the drivers') on stderr,
    // selected by RUST_LOG (for example RUST_LOG=cataglyph_nav=info); off
    // otherwise: errors reach the user as the one line below.
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("off")),
        )
        .with_writer(std::io::stderr)
        .init();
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
            // One line: the error and what it names (a missing argument is on the
            // next line), without clap's usage block and hint.
            let text = e.render().to_string();
            let line: Vec<&str> = text
                .lines()
                .map(str::trim)
                .take_while(|l| !l.starts_with("Usage:") && !l.starts_with("For more information"))
                .filter(|l| !l.is_empty())
                .collect();
            eprintln!(
                "{}",
                if line.is_empty() {
                    "error: bad arguments".into()
                } else {
                    line.join(" ")
                }
            );
            return ExitCode::from(2);
        }
    };
    let result = match cli.command {
        Command::Sim(cmd) => sim::run(cmd),
        Command::Map(cmd) => map::run(cmd),
        Command::Render(cmd) => render::run(cmd),
        Command::Features(args) => features::run(args),
        Command::Localize(args) => localize::run(args),
        Command::Plan(args) => plan::run(args),
        Command::Navigate(args) => navigate::run(*args),
        Command::Eval(cmd) => eval::run(cmd),
        Command::Robot(cmd) => robot::run(cmd),
        Command::Ptu(cmd) => ptu::run(cmd),
        Command::Panorama(cmd) => panorama::run(cmd),
        Command::Log(cmd) => log::run(cmd),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", one_line(&e));
            ExitCode::FAILURE
        }
    }
}

/// The error and its causes on one line, each cause once: a cause whose text an
/// outer message already quotes (`path: os error`) is not repeated.
fn one_line(e: &anyhow::Error) -> String {
    let mut line = e.to_string();
    for cause in e.chain().skip(1) {
        let text = cause.to_string();
        if !line.contains(&text) {
            line.push_str(": ");
            line.push_str(&text);
        }
    }
    line
}
