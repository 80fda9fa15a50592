//! Nastran OUTPUT4 (OP4) matrix files: how Nastran users hand over K, M and reduced
//! matrices. One file holds several named matrices, one after another.
//!
//! Read: ASCII (fixed-width Fortran fields, `E` or `D` exponents) and binary (Fortran
//! unformatted records framed by 4-byte length markers, little- or big-endian, 32- or 64-bit
//! integer words), dense or sparse ("bigmat": per-string header `L IROW`; "nonbigmat": one
//! packed word `IS = (L+1)·65536 + IROW`), single or double precision. Complex matrices are
//! parsed (so files mixing them can be read) but cannot be selected: K and M are real.
//! Write: ASCII, double precision, dense or bigmat sparse, 17 significant digits (exact).
//!
//! Word counts: in binary files `NW` counts 4-byte words (a double is two) or 8-byte words
//! in 64-bit files; in ASCII dense columns `NW` counts numbers, in ASCII sparse strings the
//! lengths count words as in binary. This is how Nastran writes them (checked on the
//! Nastran-written files in `offline/tests/data/op4/`).

use super::{CscMatrix, MatrixIoError};
use std::io::Write;

/// One matrix of an OP4 file.
#[derive(Clone, Debug)]
pub struct Op4Matrix {
    /// Name as written, trimmed (Nastran names are at most 8 characters).
    pub name: String,
    pub nrows: usize,
    pub ncols: usize,
    /// Nastran form: 1 square, 2 rectangular, 6 symmetric, ...
    pub form: i64,
    /// Nastran type: 1 real single, 2 real double, 3 complex single, 4 complex double.
    pub mtype: i64,
    /// The values; `None` for complex matrices.
    pub data: Option<CscMatrix>,
}

/// Parses every matrix of an OP4 file held in memory; `label` names it in errors.
pub fn parse(bytes: &[u8], label: &str) -> Result<Vec<Op4Matrix>, MatrixIoError> {
    if bytes.len() < 4 {
        return Err(MatrixIoError::Offset {
            path: label.into(),
            offset: 0,
            msg: format!(
                "file has {} bytes; an OP4 file starts with a header",
                bytes.len()
            ),
        });
    }
    // A binary file opens with a record length marker (24 or 48), which has zero bytes;
    // an ASCII header opens with right-aligned digits or blanks.
    let mats = if bytes[..4].contains(&0) {
        parse_binary(bytes, label)?
    } else {
        parse_ascii(bytes, label)?
    };
    if mats.is_empty() {
        return Err(MatrixIoError::Content {
            path: label.into(),
            msg: "no matrix found".into(),
        });
    }
    Ok(mats)
}

/// Picks the real matrix called `name` (case-insensitive), or the only real one.
pub fn select(
    mats: Vec<Op4Matrix>,
    name: Option<&str>,
    label: &str,
) -> Result<CscMatrix, MatrixIoError> {
    let names = mats
        .iter()
        .map(|m| format!("{} ({}×{}, type {})", m.name, m.nrows, m.ncols, m.mtype))
        .collect::<Vec<_>>()
        .join(", ");
    let content = |msg: String| MatrixIoError::Content {
        path: label.into(),
        msg,
    };
    let chosen = match name {
        Some(n) => mats
            .into_iter()
            .find(|m| m.name.eq_ignore_ascii_case(n.trim()))
            .ok_or_else(|| content(format!("no matrix named {n:?}; the file holds {names}")))?,
        None => {
            let mut real: Vec<Op4Matrix> = mats.into_iter().filter(|m| m.data.is_some()).collect();
            if real.len() != 1 {
                return Err(content(format!(
                    "the file holds {} real matrices ({names}); pick one by name",
                    real.len()
                )));
            }
            real.pop().expect("one element")
        }
    };
    chosen.data.ok_or_else(|| {
        content(format!(
            "matrix {} is complex (type {}); stiffness and mass matrices must be real",
            chosen.name, chosen.mtype
        ))
    })
}

/// Layout of a written OP4 matrix.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Op4Layout {
    /// Each non-zero column from its first to its last non-zero row.
    Dense,
    /// Sparse "bigmat": only the runs of non-zeros.
    Bigmat,
}

/// Writes matrices to an ASCII OP4 file (real double, `1P,3E24.16`). Names are at most 8
/// characters (Nastran's limit); longer ones are refused.
pub fn write_ascii<W: Write>(
    w: &mut W,
    mats: &[(&str, &CscMatrix)],
    layout: Op4Layout,
) -> std::io::Result<()> {
    for (name, m) in mats {
        if name.is_empty() || name.len() > 8 || !name.is_ascii() || name.contains(' ') {
            return Err(std::io::Error::new(
                std::io::ErrorKind::InvalidInput,
                format!("OP4 matrix name {name:?} must be 1 to 8 ASCII characters without blanks"),
            ));
        }
        // Fixed 8-character integer fields: a count that needs more digits would shift every
        // field after it (the sparse layout writes the row count negated, one digit less).
        let max_rows = match layout {
            Op4Layout::Dense => 99_999_999,
            Op4Layout::Bigmat => 9_999_999,
        };
        if m.nrows > max_rows || m.ncols >= 99_999_999 {
            return Err(std::io::Error::new(
                std::io::ErrorKind::InvalidInput,
                format!(
                    "OP4 matrix {name}: {} × {} does not fit the 8-character fields of this layout \
                     (at most {max_rows} rows and 99999998 columns)",
                    m.nrows, m.ncols
                ),
            ));
        }
        let form = if m.nrows != m.ncols {
            2
        } else if m.is_symmetric(0.0) {
            6
        } else {
            1
        };
        let rows_field = match layout {
            Op4Layout::Dense => m.nrows as i64,
            Op4Layout::Bigmat => -(m.nrows as i64),
        };
        writeln!(
            w,
            "{:8}{:8}{:8}{:8}{:<8}1P,3E24.16",
            m.ncols, rows_field, form, 2, name
        )?;
        for j in 0..m.ncols {
            let (a, b) = (m.col_ptr[j], m.col_ptr[j + 1]);
            if a == b {
                continue;
            }
            let rows = &m.row_idx[a..b];
            let vals = &m.values[a..b];
            match layout {
                Op4Layout::Dense => {
                    let (r0, r1) = (rows[0], rows[rows.len() - 1]);
                    let mut col = vec![0.0; r1 - r0 + 1];
                    for (r, v) in rows.iter().zip(vals) {
                        col[r - r0] = *v;
                    }
                    writeln!(w, "{:8}{:8}{:8}", j + 1, r0 + 1, col.len())?;
                    write_values(w, &col)?;
                }
                Op4Layout::Bigmat => {
                    // Runs of consecutive rows; each string costs 2 header words plus
                    // 2 words per double.
                    let mut runs = Vec::new();
                    let mut s = 0;
                    for k in 1..=rows.len() {
                        if k == rows.len() || rows[k] != rows[k - 1] + 1 {
                            runs.push((s, k));
                            s = k;
                        }
                    }
                    let words: usize = runs.iter().map(|(s, e)| 2 * (e - s) + 2).sum();
                    writeln!(w, "{:8}{:8}{:8}", j + 1, 0, words)?;
                    for (s, e) in runs {
                        writeln!(w, "{:8}{:8}", 2 * (e - s) + 1, rows[s] + 1)?;
                        write_values(w, &vals[s..e])?;
                    }
                }
            }
        }
        writeln!(w, "{:8}{:8}{:8}", m.ncols + 1, 1, 1)?;
        write_values(w, &[1.0])?;
    }
    Ok(())
}

fn write_values<W: Write>(w: &mut W, vals: &[f64]) -> std::io::Result<()> {
    for chunk in vals.chunks(3) {
        for v in chunk {
            write!(w, "{:>24}", fortran_e(*v))?;
        }
        writeln!(w)?;
    }
    Ok(())
}

/// Fortran `1P,E24.16`: one digit before the point, 16 after, exponent `E±XX` (or `E±XXX`).
fn fortran_e(v: f64) -> String {
    let s = format!("{v:.16E}");
    let (mant, exp) = s.split_once('E').expect("LowerExp output has an E");
    let e: i32 = exp.parse().expect("exponent is an integer");
    format!("{mant}E{}{:02}", if e < 0 { '-' } else { '+' }, e.abs())
}

// ---------------------------------------------------------------------------------------
// ASCII

struct Lines<'a> {
    lines: Vec<&'a str>,
    next: usize,
    label: &'a str,
}

impl<'a> Lines<'a> {
    fn err(&self, line: usize, msg: String) -> MatrixIoError {
        MatrixIoError::Line {
            path: self.label.into(),
            line,
            msg,
        }
    }
    /// Next line and its 1-based number.
    fn take(&mut self, what: &str) -> Result<(usize, &'a str), MatrixIoError> {
        let n = self.next;
        let l = self
            .lines
            .get(n)
            .ok_or_else(|| self.err(n + 1, format!("file ends; expected {what}")))?;
        self.next += 1;
        Ok((n + 1, l))
    }
}

fn field(line: &str, a: usize, b: usize) -> &str {
    let b = b.min(line.len());
    if a >= b { "" } else { line[a..b].trim() }
}

fn int_field(
    l: &Lines,
    ln: usize,
    line: &str,
    a: usize,
    b: usize,
    what: &str,
) -> Result<i64, MatrixIoError> {
    let f = field(line, a, b);
    f.parse::<i64>().map_err(|_| {
        l.err(
            ln,
            format!(
                "columns {}-{}: expected {what} (integer), found {f:?}",
                a + 1,
                b
            ),
        )
    })
}

/// A Fortran real: `E` or `D` exponent, or the exponent letter dropped (`1.5-100`).
fn parse_fortran_real(s: &str) -> Option<f64> {
    let t = s.trim().replace(['D', 'd'], "E");
    if let Ok(v) = t.parse::<f64>() {
        return Some(v);
    }
    let k = t.rfind(['+', '-'])?;
    if k == 0 || t[..k].ends_with(['E', 'e']) {
        return None;
    }
    format!("{}E{}", &t[..k], &t[k..]).parse().ok()
}

fn read_ascii_numbers(
    l: &mut Lines,
    n: usize,
    perline: usize,
    width: usize,
    out: &mut Vec<f64>,
) -> Result<(), MatrixIoError> {
    out.clear();
    while out.len() < n {
        let (ln, line) = l.take("matrix values")?;
        let k = (n - out.len()).min(perline);
        for i in 0..k {
            let f = field(line, i * width, (i + 1) * width);
            let v = parse_fortran_real(f).ok_or_else(|| {
                l.err(
                    ln,
                    format!(
                        "columns {}-{}: expected a real number, found {f:?}",
                        i * width + 1,
                        (i + 1) * width
                    ),
                )
            })?;
            if !v.is_finite() {
                return Err(l.err(ln, format!("value {f} is not finite")));
            }
            out.push(v);
        }
    }
    Ok(())
}

fn parse_ascii(bytes: &[u8], label: &str) -> Result<Vec<Op4Matrix>, MatrixIoError> {
    // Fixed-width fields are cut by byte column: a multi-byte character would straddle one.
    if let Some(offset) = bytes.iter().position(|b| !b.is_ascii()) {
        return Err(MatrixIoError::Offset {
            path: label.into(),
            offset,
            msg: "not ASCII text and not a binary OP4 file".into(),
        });
    }
    let text = std::str::from_utf8(bytes).expect("ASCII is UTF-8");
    let mut l = Lines {
        lines: text.lines().collect(),
        next: 0,
        label,
    };
    let mut mats = Vec::new();
    let mut buf = Vec::new();
    loop {
        // Skip blank lines between matrices / at the end.
        while l.next < l.lines.len() && l.lines[l.next].trim().is_empty() {
            l.next += 1;
        }
        if l.next >= l.lines.len() {
            break;
        }
        let (hl, h) = l.take("a matrix header")?;
        if h.trim_end().ends_with("|I16") {
            return Err(l.err(
                hl,
                "wide-integer (|I16) ASCII OP4 headers are not supported".into(),
            ));
        }
        let ncols = int_field(&l, hl, h, 0, 8, "NCOL")?;
        let nrows_raw = int_field(&l, hl, h, 8, 16, "NROW")?;
        let form = int_field(&l, hl, h, 16, 24, "FORM")?;
        let mtype = int_field(&l, hl, h, 24, 32, "TYPE")?;
        let name = field(h, 32, 40).to_string();
        if ncols < 0 || !(1..=4).contains(&mtype) || name.is_empty() {
            return Err(l.err(
                hl,
                format!("expected a header NCOL NROW FORM TYPE(1-4) NAME, found {h:?}"),
            ));
        }
        let (perline, width) = parse_number_format(h.get(40..).unwrap_or("")).ok_or_else(|| {
            l.err(
                hl,
                format!(
                    "expected a Fortran number format like 1P,3E23.16 after the name, found {:?}",
                    h.get(40..).unwrap_or("")
                ),
            )
        })?;
        let ncols = ncols as usize;
        if ncols > CscMatrix::max_columns_for(bytes.len()) {
            return Err(l.err(hl, implausible_ncol(ncols, bytes.len())));
        }
        let nrows = nrows_raw.unsigned_abs() as usize;
        let bigmat = nrows_raw < 0 || nrows >= 65536;
        let complex = mtype >= 3;
        let wper = if mtype % 2 == 1 { 1 } else { 2 };
        let mut t = Vec::new();
        loop {
            let (cl, c) = l.take("a column record (ICOL IROW NW)")?;
            let icol = int_field(&l, cl, c, 0, 8, "ICOL")?;
            let irow = int_field(&l, cl, c, 8, 16, "IROW")?;
            let nw = int_field(&l, cl, c, 16, 24, "NW")?;
            if icol < 1 || irow < 0 || nw < 0 {
                return Err(l.err(
                    cl,
                    format!("expected a column record ICOL>=1 IROW>=0 NW>=0, found {c:?}"),
                ));
            }
            if icol as usize > ncols {
                // End of matrix: a dummy value follows.
                read_ascii_numbers(&mut l, nw as usize, perline, width, &mut buf)?;
                break;
            }
            let col = icol as usize - 1;
            if irow > 0 {
                read_ascii_numbers(&mut l, nw as usize, perline, width, &mut buf)?;
                push_values(&l, cl, &buf, complex, irow as usize - 1, col, nrows, &mut t)?;
            } else {
                let mut left = nw;
                while left > 0 {
                    let (sl, s) = l.take("a sparse string header")?;
                    let (words, row0) = if bigmat {
                        let lw = int_field(&l, sl, s, 0, 8, "L")?;
                        let r = int_field(&l, sl, s, 8, 16, "IROW")?;
                        // L counts the IROW word and the values: at least 1, at most NW.
                        if !(1..=left).contains(&lw) {
                            return Err(l.err(
                                sl,
                                format!("sparse string length L {lw} is outside 1..={left} (the words left of NW {nw})"),
                            ));
                        }
                        left -= lw + 1;
                        (lw - 1, r)
                    } else {
                        let is = s.trim().parse::<i64>().map_err(|_| {
                            l.err(
                                sl,
                                format!(
                                    "expected a packed string header IS (integer), found {s:?}"
                                ),
                            )
                        })?;
                        let lw = (is >> 16) - 1;
                        left -= lw + 1;
                        (lw, is - ((lw + 1) << 16))
                    };
                    if words < 0 || words % wper != 0 || row0 < 1 || left < 0 {
                        return Err(l.err(sl, format!("inconsistent sparse string header {s:?} (words {words}, row {row0})")));
                    }
                    read_ascii_numbers(&mut l, (words / wper) as usize, perline, width, &mut buf)?;
                    push_values(&l, sl, &buf, complex, row0 as usize - 1, col, nrows, &mut t)?;
                }
            }
        }
        mats.push(Op4Matrix {
            name,
            nrows,
            ncols,
            form,
            mtype,
            data: (!complex).then(|| CscMatrix::from_triplets(nrows, ncols, t)),
        });
    }
    Ok(mats)
}

fn implausible_ncol(ncols: usize, len: usize) -> String {
    format!(
        "NCOL {ncols} is implausible for a file of {len} bytes (at most {} columns a byte)",
        super::MAX_COLUMNS_PER_BYTE
    )
}

fn parse_number_format(s: &str) -> Option<(usize, usize)> {
    let f = s.trim().to_ascii_uppercase();
    let f = f.strip_prefix("1P,").unwrap_or(&f);
    let p = f.find(['E', 'D'])?;
    let perline: usize = f[..p].parse().ok()?;
    let width: usize = f[p + 1..].split('.').next()?.parse().ok()?;
    (perline > 0 && width > 0).then_some((perline, width))
}

/// Appends the values of one column run starting at 0-based `row0` as triplets.
fn push_values(
    l: &Lines,
    line: usize,
    vals: &[f64],
    complex: bool,
    row0: usize,
    col: usize,
    nrows: usize,
    t: &mut Vec<(usize, usize, f64)>,
) -> Result<(), MatrixIoError> {
    let n = if complex { vals.len() / 2 } else { vals.len() };
    if row0 + n > nrows {
        return Err(l.err(
            line,
            format!(
                "rows {}..{} exceed the matrix's {nrows} rows",
                row0 + 1,
                row0 + n
            ),
        ));
    }
    if !complex {
        t.extend(vals.iter().enumerate().map(|(k, &v)| (row0 + k, col, v)));
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------
// Binary

struct Bin<'a> {
    b: &'a [u8],
    pos: usize,
    le: bool,
    /// Integer word size: 4, or 8 in files from 64-bit Nastran builds.
    word: usize,
    label: &'a str,
}

impl<'a> Bin<'a> {
    fn err(&self, offset: usize, msg: String) -> MatrixIoError {
        MatrixIoError::Offset {
            path: self.label.into(),
            offset,
            msg,
        }
    }
    fn u32_at(&self, at: usize) -> Option<u32> {
        let s: [u8; 4] = self.b.get(at..at + 4)?.try_into().ok()?;
        Some(if self.le {
            u32::from_le_bytes(s)
        } else {
            u32::from_be_bytes(s)
        })
    }
    /// One Fortran record: returns (payload offset, payload).
    fn record(&mut self, what: &str) -> Result<(usize, &'a [u8]), MatrixIoError> {
        let at = self.pos;
        let len = self.u32_at(at).ok_or_else(|| {
            self.err(
                at,
                format!("file ends; expected the length marker of {what}"),
            )
        })? as usize;
        let start = at + 4;
        let end = start + len;
        let trail = self.u32_at(end).ok_or_else(|| {
            self.err(
                at,
                format!(
                    "{what}: record of {len} bytes runs past the end of the file ({} bytes)",
                    self.b.len()
                ),
            )
        })? as usize;
        if trail != len {
            return Err(self.err(
                end,
                format!("{what}: trailing record marker {trail} does not match the leading {len}"),
            ));
        }
        self.pos = end + 4;
        Ok((start, &self.b[start..end]))
    }
    fn int(&self, p: &[u8], k: usize) -> i64 {
        let s = &p[k * self.word..(k + 1) * self.word];
        match (self.word, self.le) {
            (4, true) => i32::from_le_bytes(s.try_into().expect("4 bytes")) as i64,
            (4, false) => i32::from_be_bytes(s.try_into().expect("4 bytes")) as i64,
            (_, true) => i64::from_le_bytes(s.try_into().expect("8 bytes")),
            (_, false) => i64::from_be_bytes(s.try_into().expect("8 bytes")),
        }
    }
    fn real(&self, s: &[u8]) -> f64 {
        match (s.len(), self.le) {
            (4, true) => f32::from_le_bytes(s.try_into().expect("4 bytes")) as f64,
            (4, false) => f32::from_be_bytes(s.try_into().expect("4 bytes")) as f64,
            (_, true) => f64::from_le_bytes(s.try_into().expect("8 bytes")),
            (_, false) => f64::from_be_bytes(s.try_into().expect("8 bytes")),
        }
    }
}

fn parse_binary(bytes: &[u8], label: &str) -> Result<Vec<Op4Matrix>, MatrixIoError> {
    let first: [u8; 4] = bytes[..4].try_into().expect("length checked");
    let (le, hlen) = match (u32::from_le_bytes(first), u32::from_be_bytes(first)) {
        (n @ (24 | 48), _) => (true, n),
        (_, n @ (24 | 48)) => (false, n),
        (a, _) => {
            return Err(MatrixIoError::Offset {
                path: label.into(),
                offset: 0,
                msg: format!(
                    "expected a binary OP4 header record of 24 or 48 bytes, found a marker {a:#x}"
                ),
            });
        }
    };
    let word = if hlen == 24 { 4 } else { 8 };
    let mut b = Bin {
        b: bytes,
        pos: 0,
        le,
        word,
        label,
    };
    let mut mats = Vec::new();
    while b.pos < bytes.len() {
        let (hoff, h) = b.record("a matrix header")?;
        if h.len() != hlen as usize {
            return Err(b.err(
                hoff,
                format!(
                    "matrix header record has {} bytes, expected {hlen}",
                    h.len()
                ),
            ));
        }
        let ncols = b.int(h, 0);
        let nrows_raw = b.int(h, 1);
        let form = b.int(h, 2);
        let mtype = b.int(h, 3);
        let name = String::from_utf8_lossy(&h[4 * word..4 * word + 8])
            .trim()
            .to_string();
        if ncols < 0 || !(1..=4).contains(&mtype) {
            return Err(b.err(
                hoff,
                format!("bad header: NCOL {ncols}, TYPE {mtype} (expected NCOL >= 0, TYPE 1-4)"),
            ));
        }
        let ncols = ncols as usize;
        if ncols > CscMatrix::max_columns_for(bytes.len()) {
            return Err(b.err(hoff, implausible_ncol(ncols, bytes.len())));
        }
        let nrows = nrows_raw.unsigned_abs() as usize;
        let bigmat = nrows_raw < 0 || nrows >= 65536;
        let complex = mtype >= 3;
        let double = mtype % 2 == 0;
        // Bytes per number and words per number.
        let nbytes = if double { 8 } else { word };
        let wper = (nbytes / word) as i64;
        let mut t = Vec::new();
        loop {
            let (coff, c) = b.record("a column record")?;
            if c.len() < 3 * word {
                return Err(b.err(
                    coff,
                    format!(
                        "column record of {} bytes is shorter than its header",
                        c.len()
                    ),
                ));
            }
            let (icol, irow, nw) = (b.int(c, 0), b.int(c, 1), b.int(c, 2));
            if icol < 1 || irow < 0 || nw < 0 {
                return Err(b.err(
                    coff,
                    format!("bad column record ICOL {icol} IROW {irow} NW {nw}"),
                ));
            }
            if icol as usize > ncols {
                break;
            }
            let col = icol as usize - 1;
            let data = &c[3 * word..];
            let mut push = |off: usize, row0: i64, vals: &[u8]| -> Result<(), MatrixIoError> {
                let n = vals.len() / nbytes;
                let entries = if complex { n / 2 } else { n };
                if row0 < 1 || row0 as usize - 1 + entries > nrows {
                    return Err(b.err(
                        off,
                        format!("rows {row0}.. (+{entries}) exceed the matrix's {nrows} rows"),
                    ));
                }
                if !complex {
                    for k in 0..n {
                        let v = b.real(&vals[k * nbytes..(k + 1) * nbytes]);
                        if !v.is_finite() {
                            return Err(b.err(off + k * nbytes, format!("value {v} is not finite")));
                        }
                        t.push((row0 as usize - 1 + k, col, v));
                    }
                }
                Ok(())
            };
            if irow > 0 {
                // NW is a word count from the file: compare in words, never multiply it out.
                if (nw / wper) as u64 != (data.len() / nbytes) as u64 || data.len() % nbytes != 0 {
                    return Err(b.err(
                        coff,
                        format!(
                            "column {icol}: NW {nw} words do not fill the record of {} data bytes",
                            data.len()
                        ),
                    ));
                }
                push(coff + 3 * word, irow, data)?;
            } else {
                let mut left = nw;
                let mut p = 0usize;
                while left > 0 {
                    let hw = if bigmat { 2 } else { 1 };
                    if p + hw * word > data.len() {
                        return Err(b.err(
                            coff + 3 * word + p,
                            "sparse string header runs past its record".into(),
                        ));
                    }
                    let hdr = &data[p..];
                    let (words, row0) = if bigmat {
                        let lw = b.int(hdr, 0);
                        (lw.saturating_sub(1), b.int(hdr, 1))
                    } else {
                        let is = b.int(hdr, 0);
                        let lw = (is >> 16) - 1;
                        (lw, is - ((lw + 1) << 16))
                    };
                    let at = coff + 3 * word + p;
                    p += hw * word;
                    // The string's words come from the file: check them against the words
                    // NW has left and the bytes the record holds before sizing anything.
                    let fits = words >= 0
                        && words % wper == 0
                        && words <= left - hw as i64
                        && ((words / wper) as u64) <= ((data.len() - p) / nbytes) as u64;
                    if !fits {
                        return Err(b.err(
                            at,
                            format!(
                                "inconsistent sparse string header (words {words}, row {row0})"
                            ),
                        ));
                    }
                    left -= words + hw as i64;
                    let len = (words / wper) as usize * nbytes;
                    push(at + hw * word, row0, &data[p..p + len])?;
                    p += len;
                }
            }
        }
        mats.push(Op4Matrix {
            name,
            nrows,
            ncols,
            form,
            mtype,
            data: (!complex).then(|| CscMatrix::from_triplets(nrows, ncols, t)),
        });
    }
    Ok(mats)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_beyond_the_fixed_fields_are_refused_not_shifted() {
        let big = CscMatrix::from_triplets(16_645_897, 2, vec![(0, 0, 1.0)]);
        let mut out = Vec::new();
        let e = write_ascii(&mut out, &[("M", &big)], Op4Layout::Bigmat).unwrap_err();
        assert!(e.to_string().contains("16645897 × 2"), "{e}");
        // Dense writes the count as is: 8 digits fit, and it reads back the same.
        let mut out = Vec::new();
        write_ascii(&mut out, &[("M", &big)], Op4Layout::Dense).unwrap();
        let back = parse(&out, "big.op4").unwrap();
        assert_eq!(back[0].data.as_ref(), Some(&big));
    }

    fn sample() -> CscMatrix {
        CscMatrix::from_triplets(
            5,
            4,
            vec![
                (0, 0, 1.0 / 3.0),
                (1, 0, -2.5e-7),
                (3, 0, 4.0),
                (4, 1, 1e120),
                (2, 3, -std::f64::consts::E),
                (3, 3, 9.87654321e-150),
            ],
        )
    }

    #[test]
    fn ascii_round_trip_is_exact_both_layouts() {
        let m = sample();
        let sym = CscMatrix::from_triplets(
            3,
            3,
            vec![(0, 0, 2.0), (1, 0, -1.0), (0, 1, -1.0), (2, 2, 1.5)],
        );
        for layout in [Op4Layout::Dense, Op4Layout::Bigmat] {
            let mut buf = Vec::new();
            write_ascii(&mut buf, &[("KAA", &m), ("MAA", &sym)], layout).unwrap();
            let mats = parse(&buf, "rt.op4").unwrap();
            assert_eq!(mats.len(), 2);
            assert_eq!(mats[0].name, "KAA");
            assert_eq!(mats[1].form, 6);
            assert_eq!(mats[0].form, 2);
            assert_eq!(select(mats.clone(), Some("kaa"), "rt.op4").unwrap(), m);
            assert_eq!(select(mats, Some("MAA"), "rt.op4").unwrap(), sym);
        }
    }

    #[test]
    fn fortran_fields() {
        assert_eq!(fortran_e(-1.0), "-1.0000000000000000E+00");
        assert_eq!(fortran_e(1e-300), "1.0000000000000000E-300");
        assert_eq!(parse_fortran_real("1.5D+03"), Some(1500.0));
        assert_eq!(parse_fortran_real("-2.5-100"), Some(-2.5e-100));
        assert_eq!(parse_fortran_real("abc"), None);
        assert_eq!(parse_number_format("1P,5E16.9"), Some((5, 16)));
        assert_eq!(parse_number_format("3D24.17"), Some((3, 24)));
    }

    #[test]
    fn selection_errors() {
        let mut buf = Vec::new();
        write_ascii(
            &mut buf,
            &[("A", &sample()), ("B", &sample())],
            Op4Layout::Dense,
        )
        .unwrap();
        let e = select(parse(&buf, "x.op4").unwrap(), None, "x.op4")
            .unwrap_err()
            .to_string();
        assert!(e.contains("2 real matrices") && e.contains("A (5×4"), "{e}");
        let e = select(parse(&buf, "x.op4").unwrap(), Some("C"), "x.op4")
            .unwrap_err()
            .to_string();
        assert!(e.contains("no matrix named \"C\""), "{e}");
        assert!(
            write_ascii(
                &mut Vec::new(),
                &[("TOOLONGNAME", &sample())],
                Op4Layout::Dense
            )
            .is_err()
        );
    }

    #[test]
    fn bad_ascii_names_the_line() {
        let mut buf = Vec::new();
        write_ascii(&mut buf, &[("K", &sample())], Op4Layout::Dense).unwrap();
        let mut text = String::from_utf8(buf).unwrap();
        // Corrupt the first value (line 3).
        let lines: Vec<&str> = text.lines().collect();
        let bad = lines[2].replacen('E', "X", 1);
        text = text.replacen(lines[2], &bad, 1);
        let e = parse(text.as_bytes(), "k.op4").unwrap_err().to_string();
        assert!(
            e.starts_with("k.op4:3: columns 1-24: expected a real number"),
            "{e}"
        );
        // Truncated file.
        let cut = &text[..text.len() / 2];
        let e = parse(cut.as_bytes(), "k.op4").unwrap_err().to_string();
        assert!(
            e.contains("file ends") || e.contains("expected a real number"),
            "{e}"
        );
    }
}
