//! Reader of the `.shc` spherical-harmonic coefficient format used by IGRF.
//!
//! # Format
//! `#` lines are comments. The first other line is `n_min n_max n_epochs spline_order n_step
//! [first_year last_year]`; the next holds the `n_epochs` epochs in decimal years; then one row per
//! coefficient, `n m value_1 .. value_n_epochs` in nT, where m >= 0 is g_n^m and m < 0 is h_n^|m|.
//! Only piecewise-linear files (spline order 2, as IGRF's) are accepted.

use std::path::Path;

use super::{GeomagError, Result, nm_index};

/// The contents of a `.shc` file.
pub(super) struct Shc {
    pub n_max: usize,
    pub epochs_yr: Vec<f64>,
    pub g_nt: Vec<Vec<f64>>,
    pub h_nt: Vec<Vec<f64>>,
}

/// Parses the text of a `.shc` file; `path` names it in errors.
pub(super) fn parse(text: &str, path: &Path) -> Result<Shc> {
    let shc = ShcText { path };
    let mut rows = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim()))
        .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'));
    let (hline, header) = rows
        .next()
        .ok_or_else(|| shc.bad(0, "no header line".into()))?;
    let (n_max, n_epochs) = shc.header(hline, header)?;
    let (eline, epochs) = rows
        .next()
        .ok_or_else(|| shc.bad(hline, "no epoch line after the header".into()))?;
    let epochs_yr = shc.epochs(eline, epochs, n_epochs)?;
    let size = nm_index(n_max, n_max) + 1;
    let mut g_nt = vec![vec![0.0; size]; n_epochs];
    let mut h_nt = vec![vec![0.0; size]; n_epochs];
    let mut seen = vec![[false; 2]; size];
    for (line, l) in rows {
        let v = shc.numbers(line, l)?;
        if v.len() != n_epochs + 2 {
            return Err(shc.bad(
                line,
                format!(
                    "expected n, m and {n_epochs} values, found {} numbers",
                    v.len()
                ),
            ));
        }
        let (n, m) = (v[0] as i64, v[1] as i64);
        if n < 1 || n as usize > n_max || m.unsigned_abs() as usize > n as usize {
            return Err(shc.bad(line, format!("degree/order ({n}, {m}) out of range")));
        }
        let k = nm_index(n as usize, m.unsigned_abs() as usize);
        let (table, slot) = if m >= 0 {
            (&mut g_nt, 0)
        } else {
            (&mut h_nt, 1)
        };
        if std::mem::replace(&mut seen[k][slot], true) {
            return Err(shc.bad(line, format!("coefficient ({n}, {m}) given twice")));
        }
        for (e, value) in v[2..].iter().enumerate() {
            table[e][k] = *value;
        }
    }
    shc.check_complete(&seen, n_max)?;
    Ok(Shc {
        n_max,
        epochs_yr,
        g_nt,
        h_nt,
    })
}

/// The file being parsed, for its errors.
struct ShcText<'a> {
    path: &'a Path,
}

impl ShcText<'_> {
    /// The error at 1-based `line` (0: the file as a whole).
    fn bad(&self, line: usize, reason: String) -> GeomagError {
        GeomagError::Shc {
            path: self.path.to_owned(),
            line,
            reason,
        }
    }

    /// The whitespace-separated numbers of line `line`, `l`.
    fn numbers(&self, line: usize, l: &str) -> Result<Vec<f64>> {
        l.split_whitespace()
            .map(|w| {
                w.parse::<f64>()
                    .map_err(|_| self.bad(line, format!("`{w}` is not a number")))
            })
            .collect()
    }

    /// The header line `n_min n_max n_epochs spline_order n_step`: the maximum degree and the
    /// number of epochs, checked (spline order 2 only).
    fn header(&self, hline: usize, header: &str) -> Result<(usize, usize)> {
        let header = self.numbers(hline, header)?;
        if header.len() < 5 {
            return Err(self.bad(
                hline,
                "header needs n_min n_max n_epochs spline_order n_step".into(),
            ));
        }
        let (n_max, n_epochs, order) = (header[1] as usize, header[2] as usize, header[3] as usize);
        if order != 2 {
            return Err(self.bad(
                hline,
                format!("spline order {order} is not supported (only 2, piecewise linear)"),
            ));
        }
        if !(1..=30).contains(&n_max) || n_epochs < 2 {
            return Err(self.bad(
                hline,
                format!("implausible header: n_max {n_max}, {n_epochs} epochs"),
            ));
        }
        Ok((n_max, n_epochs))
    }

    /// The epoch line: `n_epochs` increasing epochs, decimal years.
    fn epochs(&self, eline: usize, epochs: &str, n_epochs: usize) -> Result<Vec<f64>> {
        let epochs_yr = self.numbers(eline, epochs)?;
        if epochs_yr.len() != n_epochs || epochs_yr.windows(2).any(|w| w[1] <= w[0]) {
            return Err(self.bad(
                eline,
                format!(
                    "expected {n_epochs} increasing epochs, found {}",
                    epochs_yr.len()
                ),
            ));
        }
        Ok(epochs_yr)
    }

    /// Every g_n^m (and h_n^m for m > 0) up to degree `n_max` was given (`seen[k]`: g, h).
    fn check_complete(&self, seen: &[[bool; 2]], n_max: usize) -> Result<()> {
        for n in 1..=n_max {
            for m in 0..=n {
                let k = nm_index(n, m);
                if !seen[k][0] || (m > 0 && !seen[k][1]) {
                    return Err(self.bad(
                        0,
                        format!("coefficient of degree {n}, order {m} is missing"),
                    ));
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const TINY: &str =
        "# test\n1 1 2 2 1\n 2000.0 2005.0\n1 0 -29000 -29100\n1 1 -1700 -1710\n1 -1 5000 4900\n";

    #[test]
    fn parses_a_small_file() {
        let s = parse(TINY, Path::new("t.shc")).unwrap();
        assert_eq!(s.n_max, 1);
        assert!((s.g_nt[1][nm_index(1, 0)] + 29_100.0).abs() < 1e-12);
        assert!((s.h_nt[0][nm_index(1, 1)] - 5_000.0).abs() < 1e-12);
    }

    #[test]
    fn errors_name_the_line() {
        let cases = [
            (TINY.replace("5000 4900", "5000 x"), 6),
            (TINY.replace("1 -1 5000 4900\n", ""), 0),
            (TINY.replace("1 1 -1700", "2 1 -1700"), 5),
            (TINY.replace("2000.0 2005.0", "2005.0 2000.0"), 3),
        ];
        for (text, line) in cases {
            match parse(&text, Path::new("t.shc")) {
                Err(GeomagError::Shc { line: l, .. }) => assert_eq!(l, line),
                other => panic!("expected an SHC error, got {:?}", other.map(|s| s.n_max)),
            }
        }
    }
}
