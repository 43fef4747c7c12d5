//! `scenario`: run, score and gate settle's scenarios (see [`cli`]).

mod cli;

fn main() -> std::process::ExitCode {
    cli::main()
}
