//! Wall time of a 100-object scenario (`tests/scenarios/waste-100-gen3.yaml`) run by the real
//! binary: three processes over iceoryx2, the statig orchestrator, the journal, the plots.
//! Target: under 10 s. Prints each run and the median; `cargo bench -p sortcell --bench scenario`.

use std::process::Command;
use std::time::Instant;

const RUNS: usize = 5;

fn main() {
    let repo = concat!(env!("CARGO_MANIFEST_DIR"), "/..");
    let out = format!("{repo}/target/bench-scenario");
    let mut times_s = Vec::with_capacity(RUNS);
    for run in 0..RUNS {
        let start = Instant::now();
        let status = Command::new(env!("CARGO_BIN_EXE_sortcell"))
            .current_dir(repo)
            .args([
                "run",
                "--json",
                "--scenario",
                "tests/scenarios/waste-100-gen3.yaml",
                "--out",
                &out,
            ])
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .status();
        let elapsed_s = start.elapsed().as_secs_f64();
        match status {
            Ok(s) if s.success() => {
                println!("run {run}: {elapsed_s:.3} s");
                times_s.push(elapsed_s);
            }
            other => {
                eprintln!("run {run} failed: {other:?}");
                std::process::exit(1);
            }
        }
    }
    times_s.sort_by(f64::total_cmp);
    println!(
        "100-object scenario, wall time: median {:.3} s, min {:.3} s, max {:.3} s over {RUNS} runs",
        times_s[RUNS / 2],
        times_s[0],
        times_s[RUNS - 1]
    );
}
