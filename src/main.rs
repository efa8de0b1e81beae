//! The `roadmu` binary: parse arguments, run the chosen subcommand, map the outcome to an exit code.

fn main() -> std::process::ExitCode {
    roadmu::shell::cli::main()
}

/// SIGTERM, SIGINT and SIGHUP held from the program's first instruction on
/// ([`roadmu::shell::runtime::control::hold_signals`]): an ELF constructor, which the dynamic
/// loader calls before Rust's runtime starts and `main` runs. Rust's runtime start alone takes
/// milliseconds on a loaded host (the process waits for a core); a SIGTERM in them killed the
/// daemon instead of stopping it cleanly. `main` releases them again for every command but
/// `run`, whose handlers take them over.
#[cfg(target_os = "linux")]
#[allow(unsafe_code)] // `link_section`: an entry of the ELF constructor table, as libc expects.
#[used]
#[link_section = ".init_array"]
static HOLD_SIGNALS: extern "C" fn() = {
    extern "C" fn hold() {
        // Cannot fail: the set is valid and SIG_BLOCK a valid `how`; cli::main reports if so.
        let _ = roadmu::shell::runtime::control::hold_signals();
    }
    hold
};
