//! The `mavid` command line: parses arguments, calls the library, prints, and returns the exit
//! status (0 success, 1 a check or comparison failed, 2 unusable input or a refused output).

use clap::{Parser, Subcommand};
use std::process::ExitCode;
mod cli;

#[derive(Parser)]
#[command(
    name = "mavid",
    version,
    about = "Characterize micro air vehicles and identify their flight-dynamics models"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
    /// Show no progress (bars on a terminal, occasional lines in a log) and no status lines;
    /// warnings and errors still go to stderr.
    #[arg(long, global = true)]
    quiet: bool,
}

#[derive(Subcommand)]
enum Command {
    Simulate(Box<cli::simulate::SimulateArgs>),
    Inspect(cli::inspect::InspectArgs),
    Diff(cli::diff::DiffArgs),
    Identify(Box<cli::identify::IdentifyArgs>),
    LogInfo(cli::log_info::LogInfoArgs),
    Convert(cli::convert::ConvertArgs),
    Reconstruct(Box<cli::reconstruct::ReconstructArgs>),
    Fit(cli::fit::FitArgs),
    Build(cli::build::BuildArgs),
    Sources(cli::sources::SourcesArgs),
    Trim(cli::trim::TrimArgs),
    Linearize(cli::linearize::LinearizeArgs),
    Modes(cli::modes::ModesArgs),
    Check(cli::check::CheckArgs),
    Fly(Box<cli::fly::FlyArgs>),
    Merge(cli::merge::MergeArgs),
    Freqresp(Box<cli::freqresp::FreqrespArgs>),
    Loes(Box<cli::loes::LoesArgs>),
    DesignInput(Box<cli::design_input::DesignInputArgs>),
    Report(Box<cli::report::ReportArgs>),
    Discover(Box<cli::discover::DiscoverArgs>),
    Validate(Box<cli::validate::ValidateArgs>),
    Testflight(Box<cli::testflight::TestflightArgs>),
    Pipeline(Box<cli::pipeline::PipelineArgs>),
    Export(cli::export::ExportArgs),
}

/// Restores the default action of SIGPIPE (the Rust runtime ignores it, so that a write to a
/// closed pipe fails and `println!` panics): output piped into `head` or a pager that quits
/// ends the process quietly, as it ends other command-line tools.
#[cfg(unix)]
fn default_sigpipe() {
    // SAFETY: called first thing in main, before any thread exists; SIG_DFL is a valid action.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

#[cfg(not(unix))]
fn default_sigpipe() {}

/// Largest allocation (bytes) glibc's malloc serves from its heap rather than from a fresh
/// mapping of its own, and the free memory at the heap's top it keeps rather than returning.
/// A long log's columns (8 MB per million samples each) are allocated and freed many times
/// between reading and fitting; served from fresh mappings, every one is zero-filled page by
/// page on first touch again (glibc's default threshold starts at 128 KiB). Kept in the heap
/// they are reused: for the equation-error identification of a 1,000,000-sample CSV a quarter
/// fewer page faults and a median wall time of 1.11 s against 1.29 s (README, Speed). The peak memory is unchanged;
/// memory freed late in a run is returned at exit instead of at once.
#[cfg(all(target_os = "linux", target_env = "gnu"))]
const MALLOC_KEEP: libc::c_int = 1 << 30;

/// The mmap threshold asked for where a glibc refuses [`MALLOC_KEEP`] (some versions cap it
/// at half their 64 MiB arena size).
#[cfg(all(target_os = "linux", target_env = "gnu"))]
const MALLOC_KEEP_FALLBACK: libc::c_int = 32 << 20;

/// Lets glibc's malloc reuse large freed blocks ([`MALLOC_KEEP`]).
#[cfg(all(target_os = "linux", target_env = "gnu"))]
fn reuse_large_allocations() {
    // SAFETY: called first thing in main, before any thread exists or anything is allocated
    // by mavid; mallopt only sets allocator parameters (a refusal leaves the defaults).
    unsafe {
        if libc::mallopt(libc::M_MMAP_THRESHOLD, MALLOC_KEEP) == 0 {
            libc::mallopt(libc::M_MMAP_THRESHOLD, MALLOC_KEEP_FALLBACK);
        }
        libc::mallopt(libc::M_TRIM_THRESHOLD, MALLOC_KEEP);
    }
}

#[cfg(not(all(target_os = "linux", target_env = "gnu")))]
fn reuse_large_allocations() {}

fn main() -> ExitCode {
    default_sigpipe();
    reuse_large_allocations();
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    cli::progress::install(cli.quiet);
    let status = match &cli.command {
        Command::Simulate(a) => cli::simulate::run(a),
        Command::Inspect(a) => cli::inspect::run(a),
        Command::Diff(a) => cli::diff::run(a),
        Command::Identify(a) => cli::identify::run(a),
        Command::LogInfo(a) => cli::log_info::run(a),
        Command::Convert(a) => cli::convert::run(a),
        Command::Reconstruct(a) => cli::reconstruct::run(a),
        Command::Fit(a) => cli::fit::run(a),
        Command::Build(a) => cli::build::run(a),
        Command::Sources(a) => cli::sources::run(a),
        Command::Trim(a) => cli::trim::run(a),
        Command::Linearize(a) => cli::linearize::run(a),
        Command::Modes(a) => cli::modes::run(a),
        Command::Check(a) => cli::check::run(a),
        Command::Fly(a) => cli::fly::run(a),
        Command::Merge(a) => cli::merge::run(a),
        Command::Freqresp(a) => cli::freqresp::run(a),
        Command::Loes(a) => cli::loes::run(a),
        Command::DesignInput(a) => cli::design_input::run(a),
        Command::Report(a) => cli::report::run(a),
        Command::Discover(a) => cli::discover::run(a),
        Command::Validate(a) => cli::validate::run(a),
        Command::Testflight(a) => cli::testflight::run(a),
        Command::Pipeline(a) => cli::pipeline::run(a),
        Command::Export(a) => cli::export::run(a),
    };
    ExitCode::from(status.code())
}
