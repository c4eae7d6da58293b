//! `patchtrace`: render Bézier-patch scenes, inspect models, compare intersection methods.

mod bench;
mod cli;
mod compare;
mod frames;
mod info;
mod render_cmd;

use std::process::ExitCode;

use clap::Parser;

use cli::{Cli, Command};

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command.unwrap_or_default() {
        Command::Render(args) => render_cmd::run(&args),
        Command::Info(args) => info::run(&args),
        Command::Compare(args) => compare::run(&args),
        Command::Bench(args) => bench::run(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            // One line: the cause chain joined, as `patchtrace: file:line: what is wrong`.
            eprintln!("patchtrace: {err:#}");
            ExitCode::FAILURE
        }
    }
}
