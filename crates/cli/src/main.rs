//! `sph-cli`: see the crate docs of `sph_cli`.

fn main() {
    sph_cli::install_interrupt_handler();
    let (out, err) = (&mut std::io::stdout(), &mut std::io::stderr());
    #[cfg(not(feature = "mpi"))]
    let code = sph_cli::execute(std::env::args_os(), out, err);
    #[cfg(feature = "mpi")]
    let code = on_ranks(out, err);
    std::process::exit(code);
}

/// Under `mpirun`: one rank of the launch (a world of one runs as without MPI). An
/// error on any rank ends every rank, so none waits for a rank that has gone.
#[cfg(feature = "mpi")]
fn on_ranks(out: &mut dyn std::io::Write, err: &mut dyn std::io::Write) -> i32 {
    use sph_core::Communicator;
    let world = match sph_cli::mpi_ranks::MpiWorld::start() {
        Ok(world) => std::sync::Arc::new(world),
        Err(e) => {
            let _ = writeln!(err, "error: {e}");
            return 2;
        }
    };
    let size = world.size();
    let ranks = (size > 1).then(|| world.clone() as sph_cli::Ranks);
    let code = sph_cli::execute_on(std::env::args_os(), out, err, ranks);
    if code == 2 && size > 1 {
        let _ = out.flush();
        world.abort(2);
    }
    // The last reference: dropping it finalizes MPI before the exit.
    drop(std::sync::Arc::try_unwrap(world));
    code
}
