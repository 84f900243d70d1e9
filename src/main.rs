//! The `facefactor` command: parses arguments and dispatches; the work is in the library.

mod cli;

use std::process::ExitCode;

use clap::FromArgMatches;

use cli::{Cli, Command, align, commands, export, face, sequence, speech, stimuli, view};

/// The Vulkan loader complains on every start without a runtime directory (containers, CI, ssh
/// sessions); give it a private one.
fn ensure_runtime_dir() {
    if std::env::var_os("XDG_RUNTIME_DIR").is_some() {
        return;
    }
    let user = std::env::var("USER").unwrap_or_else(|_| "user".into());
    let dir = std::env::temp_dir().join(format!("facefactor-runtime-{user}"));
    let made = std::fs::create_dir_all(&dir).and_then(|()| {
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o700))?;
        }
        Ok(())
    });
    if made.is_ok() {
        // SAFETY: called first thing in main, before any other thread exists.
        unsafe { std::env::set_var("XDG_RUNTIME_DIR", &dir) };
    }
}

/// Ctrl-C or a kill (SIGINT, SIGTERM) removes the temporary files being written, so an interrupted
/// run leaves only whole files under their final names, and exits with 130.
fn remove_temporaries_on_interrupt() {
    let installed = ctrlc::set_handler(|| {
        facefactor::fsutil::remove_temporaries();
        eprintln!("\ninterrupted: temporary files removed");
        std::process::exit(130);
    });
    if let Err(e) = installed {
        eprintln!("warning: cannot watch for Ctrl-C ({e}); an interrupted run may leave temporary files");
    }
}

/// A reader that closes standard output early (`| head`, a pager that quits) ends the command
/// quietly, as it ends `cat`: Rust ignores SIGPIPE and would panic in the next `println!`.
fn end_quietly_on_closed_stdout() {
    #[cfg(unix)]
    // SAFETY: restores the default disposition of one signal, first thing in main, before any
    // other thread exists.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

fn main() -> ExitCode {
    end_quietly_on_closed_stdout();
    ensure_runtime_dir();
    remove_temporaries_on_interrupt();
    let matches = cli::command().get_matches();
    let cli = Cli::from_arg_matches(&matches).unwrap_or_else(|e| e.exit());
    if let Some((name, sub)) = matches.subcommand()
        && let Err(e) = cli::paths::check(&cli::command(), name, sub)
    {
        eprintln!("error: {e:#}");
        return ExitCode::FAILURE;
    }
    let result = match &cli.command {
        Command::Fit(args) => commands::fit(args),
        Command::Report { model, json } => commands::report(model, *json),
        Command::Scores { model, input, output, rate } => commands::scores(model, input, output, *rate),
        Command::Figures { model, input, output, rate } => commands::figures(model, input, output, *rate),
        Command::Phones(args) => commands::phones(args),
        Command::Align(args) => align::run(args),
        Command::LearnSpeech(args) => speech::learn_speech(args),
        Command::Speak(args) => speech::speak(args),
        Command::Synth(args) => commands::synth(args),
        Command::RigEval(args) => face::rig_eval(args),
        Command::Render(args) => face::render(args),
        Command::Sequence(args) => {
            let sub = matches.subcommand_matches("sequence").expect("clap matched the sequence subcommand");
            sequence::manipulations(sub).and_then(|m| sequence::run(args, &m))
        }
        Command::Stimuli(args) => stimuli::run(args),
        Command::Export(args) => {
            let sub = matches.subcommand_matches("export").expect("clap matched the export subcommand");
            sequence::manipulations(sub).and_then(|m| export::run(args, &m))
        }
        Command::View(args) => view::run(args),
        Command::Demo { output } => commands::demo(output),
        Command::Completions { shell } => commands::completions(*shell),
        Command::Man { command } => commands::man(command.as_deref()),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
