//! Matrix Market (NIST) exchange format: the lingua franca of sparse matrices, written by
//! SciPy, MATLAB scripts, Abaqus/ANSYS export tools and our own `--export-mtx`.
//!
//! Read: `matrix coordinate|array  real|integer|double  general|symmetric|skew-symmetric`
//! (symmetric files store one triangle; we mirror it). `pattern` and `complex` files are
//! refused: stiffness and mass need real values.
//! Write: `coordinate real general` (or `symmetric`, lower triangle) with 17 significant
//! digits, so a write/read round trip is exact.

use super::{CscMatrix, MatrixIoError};
use std::io::Write;

#[derive(Clone, Copy, PartialEq)]
enum Symmetry {
    General,
    Symmetric,
    Skew,
}

/// Parses a Matrix Market file held in memory; `label` names it in errors.
pub fn parse(bytes: &[u8], label: &str) -> Result<CscMatrix, MatrixIoError> {
    let text = std::str::from_utf8(bytes).map_err(|e| MatrixIoError::Offset {
        path: label.into(),
        offset: e.valid_up_to(),
        msg: "Matrix Market files are ASCII text; found a non-text byte".into(),
    })?;
    let err = |line: usize, msg: String| MatrixIoError::Line {
        path: label.into(),
        line,
        msg,
    };
    let mut lines = text.lines().enumerate().map(|(i, l)| (i + 1, l));
    let (_, banner) = lines
        .next()
        .ok_or_else(|| err(1, "empty file; expected a %%MatrixMarket banner".into()))?;
    let words: Vec<String> = banner
        .split_whitespace()
        .map(|w| w.to_ascii_lowercase())
        .collect();
    if words.len() != 5 || words[0] != "%%matrixmarket" || words[1] != "matrix" {
        return Err(err(
            1,
            format!(
                "expected the banner '%%MatrixMarket matrix <coordinate|array> <real|integer> <general|symmetric>', found {banner:?}"
            ),
        ));
    }
    let coordinate = match words[2].as_str() {
        "coordinate" => true,
        "array" => false,
        other => {
            return Err(err(
                1,
                format!("unknown storage {other:?}; expected coordinate or array"),
            ));
        }
    };
    match words[3].as_str() {
        "real" | "double" | "integer" => {}
        other => {
            return Err(err(
                1,
                format!(
                    "field {other:?} is not supported; stiffness and mass matrices need real values"
                ),
            ));
        }
    }
    let sym = match words[4].as_str() {
        "general" => Symmetry::General,
        "symmetric" => Symmetry::Symmetric,
        "skew-symmetric" => Symmetry::Skew,
        other => {
            return Err(err(
                1,
                format!(
                    "symmetry {other:?} is not supported; expected general, symmetric or skew-symmetric"
                ),
            ));
        }
    };
    // Data lines: everything that is not blank and not a % comment.
    let mut data = lines.filter(|(_, l)| {
        let t = l.trim_start();
        !t.is_empty() && !t.starts_with('%')
    });
    let (size_line, size) = data
        .next()
        .ok_or_else(|| err(2, "missing the size line".into()))?;
    let dims: Vec<&str> = size.split_whitespace().collect();
    let parse_usize = |s: &str, line: usize, what: &str| -> Result<usize, MatrixIoError> {
        s.parse::<usize>().map_err(|_| {
            err(
                line,
                format!("expected {what} (a non-negative integer), found {s:?}"),
            )
        })
    };
    let want = if coordinate { 3 } else { 2 };
    if dims.len() != want {
        return Err(err(
            size_line,
            format!(
                "expected the size line '{}', found {size:?}",
                if coordinate {
                    "ROWS COLS ENTRIES"
                } else {
                    "ROWS COLS"
                }
            ),
        ));
    }
    let nrows = parse_usize(dims[0], size_line, "the row count")?;
    let ncols = parse_usize(dims[1], size_line, "the column count")?;
    if ncols > CscMatrix::max_columns_for(bytes.len()) {
        return Err(err(
            size_line,
            format!(
                "the column count {ncols} is implausible for a file of {} bytes (at most {} columns a byte)",
                bytes.len(),
                super::MAX_COLUMNS_PER_BYTE
            ),
        ));
    }
    if sym != Symmetry::General && nrows != ncols {
        return Err(err(
            size_line,
            format!("a symmetric matrix must be square, found {nrows} × {ncols}"),
        ));
    }
    let parse_val = |s: &str, line: usize| -> Result<f64, MatrixIoError> {
        let v: f64 = s
            .parse()
            .map_err(|_| err(line, format!("expected a real number, found {s:?}")))?;
        if !v.is_finite() {
            return Err(err(line, format!("value {s} is not finite")));
        }
        Ok(v)
    };
    let mut t = Vec::new();
    let mut push = |r: usize, c: usize, v: f64| {
        t.push((r, c, v));
        if r != c {
            match sym {
                Symmetry::General => {}
                Symmetry::Symmetric => t.push((c, r, v)),
                Symmetry::Skew => t.push((c, r, -v)),
            }
        }
    };
    if coordinate {
        let nnz = parse_usize(dims[2], size_line, "the entry count")?;
        let mut count = 0usize;
        let mut last_line = size_line;
        for (ln, l) in data.by_ref() {
            last_line = ln;
            let f: Vec<&str> = l.split_whitespace().collect();
            if f.len() != 3 {
                return Err(err(ln, format!("expected 'ROW COL VALUE', found {l:?}")));
            }
            let r = parse_usize(f[0], ln, "a 1-based row index")?;
            let c = parse_usize(f[1], ln, "a 1-based column index")?;
            if r == 0 || r > nrows || c == 0 || c > ncols {
                return Err(err(
                    ln,
                    format!(
                        "entry ({r}, {c}) is outside the {nrows} × {ncols} matrix (indices are 1-based)"
                    ),
                ));
            }
            if sym != Symmetry::General && r < c {
                return Err(err(
                    ln,
                    format!(
                        "entry ({r}, {c}) is above the diagonal; a symmetric file stores the lower triangle"
                    ),
                ));
            }
            if sym == Symmetry::Skew && r == c {
                return Err(err(
                    ln,
                    "a skew-symmetric matrix has no diagonal entries".into(),
                ));
            }
            push(r - 1, c - 1, parse_val(f[2], ln)?);
            count += 1;
            if count > nnz {
                return Err(err(
                    ln,
                    format!("more entries than the {nnz} announced on line {size_line}"),
                ));
            }
        }
        if count < nnz {
            return Err(err(
                last_line + 1,
                format!(
                    "file ends after {count} of the {nnz} entries announced on line {size_line}"
                ),
            ));
        }
    } else {
        // Array: column-major; symmetric stores the lower triangle (diagonal included),
        // skew-symmetric the strict lower triangle. The position of each value is computed
        // as it is read, never listed up front: a size line is outside data, and a 20-byte
        // file announcing 10^5 × 10^5 must not make us allocate for 10^10 entries.
        let i0 = |j: usize| match sym {
            Symmetry::General => 0,
            Symmetry::Symmetric => j,
            Symmetry::Skew => j + 1,
        };
        let (r, c) = (nrows as u128, ncols as u128);
        let expected: u128 = match sym {
            Symmetry::General => r * c,
            Symmetry::Symmetric => r * (r + 1) / 2,
            Symmetry::Skew => r * r.saturating_sub(1) / 2,
        };
        let (mut i, mut j) = (i0(0), 0usize);
        let mut k: u128 = 0;
        let mut last_line = size_line;
        for (ln, l) in data.by_ref() {
            last_line = ln;
            for tok in l.split_whitespace() {
                while j < ncols && i >= nrows {
                    j += 1;
                    i = i0(j);
                }
                if j >= ncols {
                    return Err(err(ln, format!("more values than the {expected} expected")));
                }
                let v = parse_val(tok, ln)?;
                if v != 0.0 {
                    push(i, j, v);
                }
                i += 1;
                k += 1;
            }
        }
        if k < expected {
            return Err(err(
                last_line + 1,
                format!("file ends after {k} of the {expected} values expected"),
            ));
        }
    }
    Ok(CscMatrix::from_triplets(nrows, ncols, t))
}

/// Writes `m` as `coordinate real general`, or as `symmetric` (lower triangle only) when
/// `symmetric` is set; the caller asserts that the matrix is symmetric.
pub fn write<W: Write>(w: &mut W, m: &CscMatrix, symmetric: bool) -> std::io::Result<()> {
    let keep = |i: usize, j: usize| !symmetric || i >= j;
    let nnz = m.triplets().filter(|&(i, j, _)| keep(i, j)).count();
    writeln!(
        w,
        "%%MatrixMarket matrix coordinate real {}",
        if symmetric { "symmetric" } else { "general" }
    )?;
    writeln!(w, "% written by vpg")?;
    writeln!(w, "{} {} {}", m.nrows, m.ncols, nnz)?;
    for (i, j, v) in m.triplets() {
        if keep(i, j) {
            // {:e} prints the shortest representation that round-trips exactly.
            writeln!(w, "{} {} {:e}", i + 1, j + 1, v)?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(s: &str) -> Result<CscMatrix, MatrixIoError> {
        parse(s.as_bytes(), "t.mtx")
    }

    #[test]
    fn coordinate_symmetric_is_mirrored() {
        let m = p("%%MatrixMarket matrix coordinate real symmetric\n% c\n3 3 4\n1 1 4.0\n2 1 -1\n3 2 -1e0\n3 3 2.5\n").unwrap();
        let d = m.to_dense();
        assert_eq!(d[(0, 1)], -1.0);
        assert_eq!(d[(1, 0)], -1.0);
        assert_eq!(d[(1, 2)], -1.0);
        assert_eq!(d[(2, 2)], 2.5);
        assert_eq!(d[(1, 1)], 0.0);
        assert_eq!(m.nnz(), 6);
    }

    #[test]
    fn array_size_line_is_not_trusted() {
        // 10^10 announced values in a 50-byte file: refused at its end, nothing allocated
        // for the announced size (this once listed every position up front).
        let e = p("%%MatrixMarket matrix array real general\n10000000000 2\n1\n").unwrap_err();
        assert!(e.to_string().contains("1 of the 20000000000 values"), "{e}");
        // Columns cost storage even when empty: a count the file cannot hold is refused.
        let e = p("%%MatrixMarket matrix array real general\n100000 100000\n1\n").unwrap_err();
        assert!(
            e.to_string()
                .contains("t.mtx:2: the column count 100000 is implausible"),
            "{e}"
        );
        let e = p("%%MatrixMarket matrix array real skew-symmetric\n3 3\n1 2 3 4\n").unwrap_err();
        assert!(
            e.to_string().contains("more values than the 3 expected"),
            "{e}"
        );
    }

    #[test]
    fn array_general_and_symmetric() {
        let m = p("%%MatrixMarket matrix array real general\n2 3\n1\n2\n3\n4\n5 6\n").unwrap();
        let d = m.to_dense();
        assert_eq!(d[(1, 0)], 2.0);
        assert_eq!(d[(0, 2)], 5.0);
        assert_eq!(d[(1, 2)], 6.0);
        let s = p("%%MatrixMarket matrix array real symmetric\n2 2\n1 2 3\n")
            .unwrap()
            .to_dense();
        assert_eq!((s[(0, 1)], s[(1, 0)], s[(1, 1)]), (2.0, 2.0, 3.0));
        let k = p("%%MatrixMarket matrix array real skew-symmetric\n2 2\n7\n")
            .unwrap()
            .to_dense();
        assert_eq!((k[(1, 0)], k[(0, 1)]), (7.0, -7.0));
    }

    #[test]
    fn round_trip_is_exact() {
        let t = vec![
            (0, 0, std::f64::consts::PI),
            (3, 1, -1.0 / 3.0),
            (2, 2, 1e-300),
            (1, 3, 6.02214076e23),
        ];
        let m = CscMatrix::from_triplets(4, 4, t);
        let mut buf = Vec::new();
        write(&mut buf, &m, false).unwrap();
        assert_eq!(parse(&buf, "rt.mtx").unwrap(), m);
        let s = CscMatrix::from_triplets(
            2,
            2,
            vec![(0, 0, 2.0), (1, 0, 0.1), (0, 1, 0.1), (1, 1, 1.0 / 7.0)],
        );
        let mut buf = Vec::new();
        write(&mut buf, &s, true).unwrap();
        let txt = String::from_utf8(buf.clone()).unwrap();
        assert!(
            txt.contains("symmetric\n") && txt.contains("\n2 2 3\n"),
            "{txt}"
        );
        assert_eq!(parse(&buf, "rt.mtx").unwrap(), s);
    }

    #[test]
    fn bad_files_name_the_line() {
        let cases = [
            (
                "%%MatrixMarket matrix coordinate pattern general\n2 2 1\n1 1\n",
                "t.mtx:1",
                "real",
            ),
            (
                "%%MatrixMarket matrix coordinate real general\n2 2 2\n1 1 1.0\n",
                "t.mtx:4",
                "1 of the 2",
            ),
            (
                "%%MatrixMarket matrix coordinate real general\n2 2 1\n3 1 1.0\n",
                "t.mtx:3",
                "outside",
            ),
            (
                "%%MatrixMarket matrix coordinate real general\n2 2 1\n1 1 abc\n",
                "t.mtx:3",
                "real number",
            ),
            (
                "%%MatrixMarket matrix coordinate real general\n2 2 1\n1 1 NaN\n",
                "t.mtx:3",
                "not finite",
            ),
            (
                "%%MatrixMarket matrix coordinate real symmetric\n2 2 1\n1 2 1.0\n",
                "t.mtx:3",
                "above",
            ),
            (
                "%%MatrixMarket matrix coordinate real general\n2 x 1\n",
                "t.mtx:2",
                "column count",
            ),
            ("hello\n", "t.mtx:1", "banner"),
            (
                "%%MatrixMarket matrix array real general\n2 2\n1 2 3 4 5\n",
                "t.mtx:3",
                "more values",
            ),
        ];
        for (text, at, what) in cases {
            let e = p(text).unwrap_err().to_string();
            assert!(e.contains(at) && e.contains(what), "{text:?} -> {e}");
        }
    }
}
