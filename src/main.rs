//! The `touchdown` command line: parse, run, map errors to exit codes.

use clap::{CommandFactory, Parser};

#[derive(Parser)]
#[command(
    name = "touchdown",
    version,
    about = "Glide, flare, touch down and stop: direct collocation + IPOPT"
)]
struct Cli {}

fn main() {
    let _cli = Cli::parse();
    Cli::command().print_help().ok();
}
