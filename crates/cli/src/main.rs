//! `spacetime`: inspect, build operators on, and edit temporally coherent mesh sequences.

mod commands;
mod input;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// Process temporally coherent mesh sequences (K frames of one triangle mesh).
#[derive(Parser)]
#[command(name = "spacetime", version, about, long_about = None,
    after_help = "Examples:\n  spacetime fixture bar --frames 5 --out bar/\n  spacetime info bar/ --json\n\nNo command ever replaces an input (checked through links, .. and hard links) or anything\nbut a regular file; a command's outputs are written whole or not at all, Ctrl-C included;\nvalues out of range (coordinates beyond 1e100, time steps whose measures would overflow)\nare refused, and so is a solve larger than the memory available (SPACETIME_MEMORY_LIMIT\nsets that figure). Errors are one line, exit code 1. The guarantees and ranges:\ndocs/file-formats.md.")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Describe a sequence: counts, topology, bounding box, edge lengths, motion.
    Info(commands::info::Args),
    /// Write a generated example sequence (no input files needed).
    Fixture(commands::fixture::Args),
    /// Build a 3D+t operator (stiffness, mass or a Laplacian) and write it as Matrix Market (.mtx) or scipy .npz.
    Operator(commands::operator::Args),
    /// Edit a sequence by spacetime ARAP from a JSON edit file.
    Edit(commands::edit::Args),
    /// Smooth a sequence in space and time at once: implicit steps of the 3D+t operator.
    Smooth(commands::smooth::Args),
    /// The lowest eigenpairs of the 3D+t Laplacian, their pictures and the heat kernel signature.
    Spectrum(commands::spectrum::Args),
    /// Add reproducible Gaussian noise to every vertex of every frame (for benchmarks).
    Noise(commands::noise::Args),
    /// The main job on a built-in example: the paper's bar experiments, frames, filmstrips, report.
    Demo(commands::demo::Args),
    /// Render a sequence (and optionally a second one beside it) as a filmstrip PNG.
    Render(commands::render::Args),
    /// Export a sequence as glTF 2.0 binary: one morph target per frame and an animation.
    ExportGltf(commands::render::GltfArgs),
    /// Write one self-contained HTML page that plays a sequence (or two, compared) in the browser.
    View(commands::view::Args),
}

/// A negative number after a long option, joined to it (`--alpha -2.5e-4` as
/// `--alpha=-2.5e-4`): clap's test of a negative number takes no sign in an exponent,
/// so it read `-2.5e-4` as the flags `-2...` ("unexpected argument '-2' found").
fn join_negative_values(args: impl IntoIterator<Item = std::ffi::OsString>) -> Vec<std::ffi::OsString> {
    let mut out: Vec<std::ffi::OsString> = Vec::new();
    for arg in args {
        let negative = arg.to_str().is_some_and(|s| s.starts_with('-') && s.parse::<f64>().is_ok());
        let option = |p: &str| p.starts_with("--") && p.len() > 2 && !p.contains('=');
        match out.last_mut() {
            Some(last) if negative && last.to_str().is_some_and(option) => {
                last.push("=");
                last.push(&arg);
            }
            _ => out.push(arg),
        }
    }
    out
}

fn main() -> ExitCode {
    // Output piped into a reader that stops early (`spacetime info seq | head -3`) ends
    // the process as it ends `cat` or `ls`: Rust ignores SIGPIPE, so the next print
    // would fail and report an internal error instead.
    #[cfg(unix)]
    // SAFETY: restoring a signal's default disposition before any thread is started.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    // Ctrl-C (or SIGTERM, SIGHUP) while outputs are written leaves all or none of them:
    // the signal is held until the staged files are removed or all are in place.
    spacetime_io::interrupt::install();
    // A bug must still end in one line, not a backtrace.
    std::panic::set_hook(Box::new(|info| {
        let msg = info
            .payload()
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| info.payload().downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "unknown".into());
        eprintln!("error: internal error ({msg}); please report it");
    }));
    // Every option's value may look like a negative number, so that `--count -3` is
    // refused by the option's own range ("-3 is not in 1..=2000"), not taken for an
    // unknown flag.
    use clap::{CommandFactory, FromArgMatches};
    let command = Cli::command().mut_subcommands(|sub| {
        sub.mut_args(|a| {
            let takes_values = a.get_action().takes_values() && !a.is_positional();
            if takes_values {
                a.allow_negative_numbers(true)
            } else {
                a
            }
        })
    });
    let args = join_negative_values(std::env::args_os());
    let cli = match command.try_get_matches_from(args).and_then(|m| Cli::from_arg_matches(&m)) {
        Ok(cli) => cli,
        Err(e) => return usage_error(e),
    };
    let result = match cli.command {
        Command::Info(a) => commands::info::run(a),
        Command::Fixture(a) => commands::fixture::run(a),
        Command::Operator(a) => commands::operator::run(a),
        Command::Edit(a) => commands::edit::run(a),
        Command::Smooth(a) => commands::smooth::run(a),
        Command::Noise(a) => commands::noise::run(a),
        Command::Spectrum(a) => commands::spectrum::run(a),
        Command::Demo(a) => commands::demo::run(a),
        Command::Render(a) => commands::render::run(a),
        Command::ExportGltf(a) => commands::render::run_gltf(a),
        Command::View(a) => commands::view::run(a),
    };
    let code = match result {
        Ok(()) => {
            if let Some(signal) = spacetime_io::interrupt::held_name() {
                eprintln!("note: interrupted by {signal} while writing; every output was finished first");
            }
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {}", spacetime_io::error_line(e.as_ref()));
            ExitCode::FAILURE
        }
    };
    // A signal held through a write ends the process now, as it would have at once.
    spacetime_io::interrupt::end_if_interrupted();
    code
}

/// `--help` and `--version` print as clap writes them; every other argument error is one
/// line with exit code 1, like every other error.
fn usage_error(e: clap::Error) -> ExitCode {
    use clap::error::ErrorKind;
    if matches!(e.kind(), ErrorKind::DisplayHelp | ErrorKind::DisplayVersion) {
        let _ = e.print();
        return ExitCode::SUCCESS;
    }
    if e.kind() == ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand {
        let _ = e.print();
        return ExitCode::FAILURE;
    }
    let text = e.to_string();
    // The message is the first paragraph (a missing argument lists the names on the
    // lines after it), joined into one line.
    let first: Vec<&str> = text.lines().take_while(|l| !l.trim().is_empty()).map(str::trim).collect();
    let first = first.join(" ");
    let first = first.strip_prefix("error: ").unwrap_or(&first);
    let tip =
        text.lines().map(str::trim).find(|l| l.starts_with("tip:")).map(|t| format!(" ({t})")).unwrap_or_default();
    eprintln!("error: {first}{tip} (see --help)");
    ExitCode::FAILURE
}
