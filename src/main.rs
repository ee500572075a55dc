//! The `graspbed` binary: the command line lives in the library ([`graspbed::cli`]), so the
//! Python wheel's console script and this binary are the same program.

use std::process::ExitCode;

/// Trials allocate and free frame-sized buffers (megabytes) many times a second; glibc's
/// allocator hands those back to the kernel each time and pays a page fault per page on the
/// next trial. mimalloc keeps them.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn main() -> ExitCode {
    graspbed::cli::main(std::env::args_os())
}
