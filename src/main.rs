//! The `sarnet` command line: rendering, meshes, datasets, training,
//! evaluation and benchmarks.

mod commands;

use clap::Parser;

fn main() {
    let cli = commands::Cli::parse();
    quiet_wayland_probe();
    sarnet_trainer::train::keep_freed_memory(cli.trains());
    if let Err(e) = commands::run(cli) {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}

/// Vulkan drivers probe for a Wayland display and print an error line
/// for each probe when XDG_RUNTIME_DIR is unset (as on a headless server).
/// Point it at a private directory before any thread starts.
fn quiet_wayland_probe() {
    if std::env::var_os("XDG_RUNTIME_DIR").is_none() {
        let dir = std::env::temp_dir().join("sarnet-runtime");
        if std::fs::create_dir_all(&dir).is_ok() {
            std::env::set_var("XDG_RUNTIME_DIR", &dir);
        }
    }
}
