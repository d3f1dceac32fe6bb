//! Cross-validation table of the README: every bundled paper scene, engine in force and joint
//! mode at three steps, against the ODE backend. Max |difference| of N/P0 over the full span
//! and the observed convergence order as dt halves.
//!
//!     cargo run --release --example crossval

use squeal::analysis::compare::compare;
use squeal::analysis::table::PAPER_SCENES;
use squeal::settings::SpringMode;
use squeal::Scene;
use std::path::Path;

fn main() {
    let dts = [1e-6, 5e-7, 2.5e-7];
    println!("| scene | springs | max diff, dt = 1e-6 | 5e-7 | 2.5e-7 | observed order | agree (5e-3) until, dt = 1e-6 |");
    println!("|---|---|---|---|---|---|---|");
    for (path, text) in PAPER_SCENES {
        let base = Scene::parse(text, Path::new(path)).expect("bundled scene");
        for mode in [SpringMode::Force, SpringMode::Joint] {
            let mut diffs = Vec::new();
            let mut agree = 0.0;
            for (i, &dt) in dts.iter().enumerate() {
                let mut s = base.clone();
                s.engine.dt = dt;
                s.engine.springs = mode;
                let c = compare(&s, 5e-3).expect("both backends run");
                diffs.push(c.max_abs);
                if i == 0 {
                    agree = c.agree_until;
                }
            }
            let orders: Vec<String> = diffs
                .windows(2)
                .map(|w| format!("{:.2}", (w[0] / w[1]).log2()))
                .collect();
            println!(
                "| {} | {:?} | {:.2e} | {:.2e} | {:.2e} | {} | {} |",
                Path::new(path).file_stem().unwrap().to_string_lossy(),
                mode,
                diffs[0],
                diffs[1],
                diffs[2],
                orders.join(", "),
                if agree >= base.t_end {
                    format!("{} s (whole span)", base.t_end)
                } else {
                    format!("{agree:.4} s")
                }
            );
        }
    }
}
