//! The `wheelflat` command line: run one case, draw the track's Green's function, sweep a study,
//! redraw a sweep's chart, and scale a study out over Slurm.
//!
//! Exit codes: 0 success; 1 the run failed (numerics, files); 2 bad input (a case, a study or a
//! flag), reported before any work starts.

mod cli;

fn main() {
    std::process::exit(cli::main());
}
