//! `anseroids`: see the library's [`anseroids::cli`].

fn main() -> std::process::ExitCode {
    anseroids::cli::main()
}
