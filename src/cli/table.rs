//! `squeal table`: reproduce the paper's Table 1 from the bundled scenes.

use super::{Failure, OutDir};
use crate::analysis::table;
use crate::output::write_atomic;
use crate::run::Backend;
use std::path::Path;

pub(super) fn table(backend: Backend, out: &Path) -> Result<(), Failure> {
    let t0 = std::time::Instant::now();
    let dir = OutDir::create(out)?;
    let rows = table::reproduce(backend)?;
    let p = dir.dest("table1.csv");
    write_atomic(&dir.file("table1.csv"), table::csv(&rows).as_bytes())
        .map_err(Failure::write(&p))?;
    dir.commit()?;
    println!(
        "Table 1 reproduced on the {backend} backend ({:.2} s wall):\n",
        t0.elapsed().as_secs_f64()
    );
    print!("{}", table::markdown(&rows));
    println!("wrote {}", p.display());
    Ok(())
}
