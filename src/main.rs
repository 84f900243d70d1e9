//! The `facefactor` command: parses arguments and dispatches; the work is in the library.

mod cli;

use std::process::ExitCode;

use clap::Parser;

use cli::{Cli, Command, commands, face};

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Fit(args) => commands::fit(args),
        Command::Report { model, json } => commands::report(model, *json),
        Command::Scores { model, input, output, rate } => commands::scores(model, input, output, *rate),
        Command::Figures { model, input, output, rate } => commands::figures(model, input, output, *rate),
        Command::Phones(args) => commands::phones(args),
        Command::Synth(args) => commands::synth(args),
        Command::RigEval(args) => face::rig_eval(args),
        Command::Render(args) => face::render(args),
        Command::Demo { output } => commands::demo(output),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
