//! `nmp-ilc`: the command-line tool. Exit codes: 0 success, 1 an output could not be written, 2 bad input,
//! 3 the run diverged or left the design region (its results up to that point are written), 4 an external plant
//! (`run --plant-command`/`--plant-connect`) failed: a bad line, end of file, it exited or did not answer in
//! time (the results up to that point are written), 130 interrupted.
#![forbid(unsafe_code)]

use std::process::ExitCode;

use nmp_ilc_cli::{Failure, analyze, campaigns, commands, compare};

use clap::{CommandFactory, FromArgMatches, Parser, Subcommand};

/// Iterative learning control with periodic stable inversion for non-minimum-phase plants (exact asymptotic
/// output tracking, N. G. Kim, 2022): any plant from its equations (single-input or square), or an external
/// process as the true plant; the paper's cart-pole and other plants as presets.
#[derive(Debug, Parser)]
#[command(name = "nmp-ilc", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Run one learning experiment (the `paper` preset by default); write results and figures.
    Run(commands::RunArgs),
    /// Print a preset as a complete, commented TOML config file to start from.
    Config(commands::ConfigArgs),
    /// The paper's Fig. 9 for any plant: the nominal case and the corners of the true plant's uncertain
    /// parameters at +-spread (`[robustness] parameters`; the cart-pole's m_c, m_p, l by default), in parallel.
    Robustness(campaigns::RobustnessArgs),
    /// A Monte Carlo campaign over the true plant's uncertain parameters (`--vary` or `[robustness]
    /// parameters`; the cart-pole's m_c, m_p, l, optionally its disturbance and friction), in parallel and in
    /// shards.
    Sweep(campaigns::SweepArgs),
    /// Merge the folders of sharded sweeps into one campaign.
    Merge(campaigns::MergeArgs),
    /// Learning laws side by side, on the case and with --corners on its +-spread corners, in parallel.
    Compare(compare::CompareArgs),
    /// The linear theory next to the simulation: the true plant's learning map per harmonic under the nominal
    /// design, the paper law's contraction and its predicted convergence, on the case and its corners.
    Analyze(analyze::AnalyzeArgs),
}

fn main() -> ExitCode {
    let command = Cli::command().mut_subcommand("robustness", campaigns::robustness_help);
    let cli = match command.try_get_matches().and_then(|m| Cli::from_arg_matches(&m)) {
        Ok(cli) => cli,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    let result = match cli.command {
        Command::Run(args) => commands::run(&args),
        Command::Config(args) => commands::config(&args),
        Command::Robustness(args) => campaigns::robustness(&args),
        Command::Sweep(args) => campaigns::sweep(&args),
        Command::Merge(args) => campaigns::merge(&args),
        Command::Compare(args) => compare::compare(&args),
        Command::Analyze(args) => analyze::analyze(&args),
    };
    // One exit-code map for every front end (`Failure::exit_code`).
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(failure) => {
            match &failure {
                Failure::Interrupted => {}
                Failure::Diverged(msg) => eprintln!("stopped: {msg}"),
                Failure::PlantFailed(msg) => eprintln!("plant failed: {msg}"),
                Failure::BadInput(_) | Failure::Other(_) => eprintln!("error: {failure}"),
            }
            ExitCode::from(failure.exit_code())
        }
    }
}
