//! `sph-cli`: see the crate docs of `sph_cli`.

fn main() {
    sph_cli::install_interrupt_handler();
    let code = sph_cli::execute(std::env::args_os(), &mut std::io::stdout(), &mut std::io::stderr());
    std::process::exit(code);
}
