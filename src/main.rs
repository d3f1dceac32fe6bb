//! The `squeal` binary: see `squeal --help` and the README.
fn main() -> std::process::ExitCode {
    // Rust ignores SIGPIPE, so a closed stdout (`squeal run ... | head -1`) makes `println!`
    // panic. Restore the default action: the process ends quietly, like any Unix filter.
    // Output files are committed before anything is printed, so they are complete.
    // SAFETY: called first in main, before any thread exists; SIG_DFL is a valid action.
    #[cfg(unix)]
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    squeal::cli_main()
}
