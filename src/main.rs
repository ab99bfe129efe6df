//! The `mavid` command line: parses arguments and calls the library.

use clap::{Parser, Subcommand};
use mavid::commands;

#[derive(Parser)]
#[command(
    name = "mavid",
    version,
    about = "Characterize micro air vehicles and identify their flight-dynamics models"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    Simulate(Box<commands::simulate::SimulateArgs>),
    Inspect(commands::inspect::InspectArgs),
    Diff(commands::diff::DiffArgs),
    Identify(Box<commands::identify::IdentifyArgs>),
    LogInfo(commands::log_info::LogInfoArgs),
    Fit(commands::fit::FitArgs),
    Build(commands::build::BuildArgs),
    Sources(commands::sources::SourcesArgs),
    Trim(commands::trim::TrimArgs),
    Linearize(commands::linearize::LinearizeArgs),
    Modes(commands::modes::ModesArgs),
    Check(commands::check::CheckArgs),
    Fly(Box<commands::fly::FlyArgs>),
    Report(Box<commands::report::ReportArgs>),
    Discover(Box<commands::discover::DiscoverArgs>),
    Validate(Box<commands::validate::ValidateArgs>),
    Testflight(Box<commands::testflight::TestflightArgs>),
    Pipeline(Box<commands::pipeline::PipelineArgs>),
}

fn main() {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            std::process::exit(code);
        }
    };
    let status = match &cli.command {
        Command::Simulate(a) => commands::simulate::run(a),
        Command::Inspect(a) => commands::inspect::run(a),
        Command::Diff(a) => commands::diff::run(a),
        Command::Identify(a) => commands::identify::run(a),
        Command::LogInfo(a) => commands::log_info::run(a),
        Command::Fit(a) => commands::fit::run(a),
        Command::Build(a) => commands::build::run(a),
        Command::Sources(a) => commands::sources::run(a),
        Command::Trim(a) => commands::trim::run(a),
        Command::Linearize(a) => commands::linearize::run(a),
        Command::Modes(a) => commands::modes::run(a),
        Command::Check(a) => commands::check::run(a),
        Command::Fly(a) => commands::fly::run(a),
        Command::Report(a) => commands::report::run(a),
        Command::Discover(a) => commands::discover::run(a),
        Command::Validate(a) => commands::validate::run(a),
        Command::Testflight(a) => commands::testflight::run(a),
        Command::Pipeline(a) => commands::pipeline::run(a),
    };
    std::process::exit(status.code());
}
