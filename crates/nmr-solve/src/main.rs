//! `nmr-solve FILE [--backend active-set|clarabel] [--repeat N]` (being written).

fn main() {
    eprintln!("nmr-solve: not built yet");
    std::process::exit(2);
}
