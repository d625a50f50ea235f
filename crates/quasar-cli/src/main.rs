//! The `quasar` command: render scenes, merge sample ranges, compare images.

mod adaptive_cmd;
mod bench;
mod compare;
mod integrator_args;
mod points;
mod render_cmd;
mod study;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// Quasar: a Monte Carlo path tracer whose strength is sampling.
#[derive(Parser)]
#[command(name = "quasar", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Render a Mitsuba 3 scene (no SCENE: the built-in Cornell box).
    Render(Box<render_cmd::RenderArgs>),
    /// Combine raw accumulations of sample ranges into one image.
    Merge(render_cmd::MergeArgs),
    /// Compare two images: MSE, relMSE, RMSE, PSNR, mean difference.
    Compare(compare::CompareArgs),
    /// Error-vs-samples studies on test integrands and scenes.
    Study(study::StudyArgs),
    /// Sample patterns and their discrepancy.
    Points(points::PointsArgs),
    /// Ray-casting and rendering benchmarks.
    Bench(bench::BenchArgs),
}

/// An error with the exit status it maps to.
pub struct Failure {
    /// 1: failure while working; 2: bad input or usage.
    pub status: u8,
    /// What to tell the user.
    pub message: String,
}

impl From<quasar::Error> for Failure {
    fn from(e: quasar::Error) -> Self {
        Failure {
            status: if e.is_bad_input() { 2 } else { 1 },
            message: e.to_string(),
        }
    }
}

impl Failure {
    /// A usage error (status 2).
    pub fn usage(message: impl Into<String>) -> Self {
        Failure {
            status: 2,
            message: message.into(),
        }
    }
}

fn main() -> ExitCode {
    // A reader that closes the pipe early (`quasar bench rays | head -1`)
    // ends the process quietly, as it does other Unix tools, instead of
    // making `println!` panic: Rust ignores SIGPIPE by default.
    #[cfg(unix)]
    // SAFETY: restoring the default disposition of one signal before any
    // thread is started.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Render(args) => render_cmd::render(*args),
        Command::Merge(args) => render_cmd::merge(args),
        Command::Compare(args) => compare::compare(args),
        Command::Points(args) => points::points(args, &quasar::sampling::make_sampler),
        Command::Study(args) => study::study(args),
        Command::Bench(args) => bench::bench(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => {
            eprintln!("quasar: error: {}", f.message);
            ExitCode::from(f.status)
        }
    }
}
