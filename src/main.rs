//! The `dlrc` command: parses arguments, calls the library, maps the
//! outcome to an exit code. All IO lives in `cli`.

mod cli;

fn main() {
    std::process::exit(cli::main());
}
