//! The `regionmap` command: a thin shell over [`regionmap::cli`].

fn main() -> std::process::ExitCode {
    regionmap::cli::main()
}
