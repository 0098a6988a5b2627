//! The `skyscatter` command line: precompute tables, probe the physics, print presets.

mod cli;

fn main() {
    std::process::exit(cli::run());
}
