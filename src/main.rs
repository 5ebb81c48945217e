//! The `calval` command line: a thin layer over the library.
//!
//! Exit codes: 0 success (every validation passed), 1 a validation failed, 2 an error.

mod cli;

use std::process::ExitCode;

fn main() -> ExitCode {
    tune_allocator();
    match cli::run() {
        Ok(outcome) => outcome.exit_code(),
        Err(e) => {
            eprintln!("calval: error: {e}");
            ExitCode::from(2)
        }
    }
}

/// Fixes glibc's mmap threshold at 1 MiB. By default glibc raises it to the largest block freed
/// (up to 32 MiB), after which a long pass's per-sample vectors, allocated again at every
/// propagation, come from the heap and stay there once freed: a 24 h pass then peaks at about
/// 60 MB more resident memory than it holds (docs/benchmarks.md). A fixed threshold returns every
/// block of 1 MiB or more to the system when it is freed. Elsewhere than glibc: nothing.
fn tune_allocator() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        const MMAP_THRESHOLD_BYTES: libc::c_int = 1 << 20;
        // SAFETY: mallopt only sets a parameter of the allocator, before any thread starts; it
        // returns 0 when the value is refused, which leaves glibc's default (nothing to do).
        #[allow(unsafe_code)]
        unsafe {
            libc::mallopt(libc::M_MMAP_THRESHOLD, MMAP_THRESHOLD_BYTES);
        }
    }
}
