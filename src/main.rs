//! The `sarnet` command line: rendering, meshes, datasets, training,
//! evaluation and benchmarks.

mod commands;

use clap::Parser;

fn main() {
    let cli = commands::Cli::parse();
    if let Err(e) = commands::run(cli) {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}
