//! `dem-server`: not implemented yet (see the open issue); refuses to run.
fn main() {
    eprintln!("dem-server: not implemented yet");
    std::process::exit(1);
}
