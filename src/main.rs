//! The `squeal` binary: see `squeal --help` and the README.
fn main() -> std::process::ExitCode {
    squeal::cli::main()
}
