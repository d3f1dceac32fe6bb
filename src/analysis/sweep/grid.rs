//! The sweep grid: the swept keys with their values (from `FROM:TO:STEP` or lists), and
//! the Cartesian product's point `i`, first axis outermost.

use serde::{Deserialize, Serialize};

/// One swept key and its values.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Axis {
    /// Dotted scene key, e.g. `support.a1_deg`, `contact.k[0]`, `friction.mu`, `t_end`.
    pub key: String,
    pub values: Vec<f64>,
}

/// Parse `FROM:TO:STEP` (inclusive, values `FROM + i STEP` computed without accumulation),
/// a comma list `A,B,C`, or a single value.
pub fn parse_values(s: &str) -> Result<Vec<f64>, String> {
    let num = |t: &str| -> Result<f64, String> {
        let v: f64 = t
            .trim()
            .parse()
            .map_err(|_| format!("`{t}` is not a number"))?;
        if v.is_finite() {
            Ok(v)
        } else {
            Err(format!("`{t}` is not finite"))
        }
    };
    if s.contains(':') {
        let p: Vec<&str> = s.split(':').collect();
        if p.len() != 3 {
            return Err(format!("`{s}`: expected FROM:TO:STEP"));
        }
        let (a, b, h) = (num(p[0])?, num(p[1])?, num(p[2])?);
        if h == 0.0 || (b - a) * h < 0.0 {
            return Err(format!(
                "`{s}`: STEP must be non-zero and lead from FROM to TO"
            ));
        }
        // Count in f64 first: a tiny step would saturate the integer cast.
        let nf = ((b - a) / h + 1e-9).floor() + 1.0;
        if !(nf <= MAX_AXIS_VALUES as f64) {
            return Err(format!(
                "`{s}`: {nf:.3e} values is too many (at most {MAX_AXIS_VALUES})"
            ));
        }
        let n = nf as usize;
        // Rounded to 12 significant digits, so 0:0.5:0.01 gives 0.09, not 0.09000000000000001.
        Ok((0..n)
            .map(|i| {
                let v = a + i as f64 * h;
                format!("{v:.11e}")
                    .parse()
                    .expect("a formatted float parses")
            })
            .collect())
    } else {
        s.split(',').map(num).collect()
    }
}

/// Most values on one swept axis.
pub const MAX_AXIS_VALUES: usize = 1_000_000;
/// Most points in a grid (the product of the axes).
pub const MAX_GRID_POINTS: usize = 10_000_000;

/// The sweep grid.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Grid {
    pub axes: Vec<Axis>,
}

impl Grid {
    /// Number of grid points.
    pub fn len(&self) -> usize {
        self.axes.iter().map(|a| a.values.len()).product()
    }
    /// Number of grid points, or `None` past [`MAX_GRID_POINTS`] (checked before any work).
    pub fn checked_len(&self) -> Option<usize> {
        self.axes
            .iter()
            .try_fold(1usize, |n, a| n.checked_mul(a.values.len()))
            .filter(|&n| n <= MAX_GRID_POINTS)
    }
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Values of point `i` (first axis outermost, last fastest).
    pub fn point(&self, mut i: usize) -> Vec<f64> {
        let mut v = vec![0.0; self.axes.len()];
        for (k, a) in self.axes.iter().enumerate().rev() {
            let n = a.values.len();
            v[k] = a.values[i % n];
            i /= n;
        }
        v
    }
    /// The (key, value) overrides of point `i`.
    pub fn overrides(&self, i: usize) -> Vec<(String, f64)> {
        self.axes
            .iter()
            .map(|a| a.key.clone())
            .zip(self.point(i))
            .collect()
    }
}
