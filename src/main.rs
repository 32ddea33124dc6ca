//! The `geartwin` command line: thin subcommands over the library.

mod cli;

fn main() -> std::process::ExitCode {
    cli::run()
}
