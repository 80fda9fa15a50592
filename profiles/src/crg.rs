//! OpenCRG road files: read and write all four data encodings (KRBI, KDBI, LRFI, LDFI).
//!
//! Format rules (ASAM OpenCRG data format; field notes): an ISO-8859-1 text header of
//! sections opened by `$KEYWORD` and closed at the next line starting with `$`; `*` in
//! column 1 comments a line, `!` starts an inline comment; `$ROAD_CRG` holds `KEY = value`
//! records; `$KD_Definition` names the encoding (`#:KRBI` default) and the channels (`D:`
//! lines; `U:` lines are virtual and carry no data); the data follow the separator line of
//! `$` characters. Binary data are big-endian IEEE floats (f32 KRBI, f64 KDBI), one stream of
//! rows (one row per u station, all channels), padded with NaN to a multiple of 80 bytes.
//! Text data: fixed-width fields (LRFI 10 × 8 per line, LDFI 20 × 4), each row on new lines;
//! a field with characters outside `[0-9+-.eEdD ]` is NaN (missing).
//!
//! Reading: keys are case-insensitive; long sections are either numbered (positions from
//! `LONG_SECTION_V_RIGHT/LEFT`, or centred on the reference line from
//! `LONG_SECTION_V_INCREMENT` alone, as MATLAB and most readers do) or given explicitly
//! (`D:long section at v = X,m`). Reference line slope and banking channels, when present,
//! are added to the heights (`z += z_ref(u) + banking(u)·v`, with `z_ref` the integral of the
//! slope from `REFERENCE_LINE_START_Z`); the heading `phi` only bends the line in x/y, which
//! u/v evaluation does not need, so it is read and dropped. `$ROAD_CRG_OPTS`, `_MODS` and
//! `_FILE` are skipped. A data block shorter than the header promises is an error (the C
//! API does not check it).
//!
//! Writing: always the start/end u, the v range and both increments (the C reader otherwise
//! reads binary data as one row, or starts v at 0), header records ≤ 72 bytes, positions
//! rounded to whole millimetres as checkers expect.

use crate::surface::Surface;

/// The four data encodings.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Encoding {
    /// Binary, big-endian f32 (the default).
    Krbi,
    /// Binary, big-endian f64.
    Kdbi,
    /// Text, 10-character fields, 8 per line.
    Lrfi,
    /// Text, 20-character fields, 4 per line.
    Ldfi,
}

impl Encoding {
    pub fn parse(s: &str) -> Option<Encoding> {
        match s.trim().to_ascii_uppercase().as_str() {
            "KRBI" => Some(Encoding::Krbi),
            "KDBI" => Some(Encoding::Kdbi),
            "LRFI" => Some(Encoding::Lrfi),
            "LDFI" => Some(Encoding::Ldfi),
            _ => None,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Encoding::Krbi => "KRBI",
            Encoding::Kdbi => "KDBI",
            Encoding::Lrfi => "LRFI",
            Encoding::Ldfi => "LDFI",
        }
    }

    fn field(self) -> (usize, usize) {
        match self {
            Encoding::Lrfi => (10, 8),
            Encoding::Ldfi => (20, 4),
            Encoding::Krbi => (4, 20),
            Encoding::Kdbi => (8, 10),
        }
    }
}

/// Why a CRG file cannot be read or written. Positions are 1-based header lines or byte
/// offsets of the data block.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CrgError {
    #[error("line {line}: {msg}")]
    Header { line: usize, msg: String },
    #[error("missing {what}")]
    Missing { what: String },
    #[error("inconsistent header: {0}")]
    Inconsistent(String),
    #[error("data line {line}, field {field}: expected a number, got {text:?}")]
    BadField {
        line: usize,
        field: usize,
        text: String,
    },
    #[error(
        "data block truncated: the header describes {expected} values ({rows} rows × {channels} channels), the file holds {found}{at}"
    )]
    Truncated {
        expected: usize,
        found: usize,
        rows: usize,
        channels: usize,
        at: String,
    },
    #[error(
        "the file holds no road data, only a reference to another CRG file ({0}); load that file"
    )]
    Reference(String),
    #[error("cannot write: {0}")]
    Write(String),
}

#[derive(Clone, Debug, PartialEq)]
enum Channel {
    Phi,
    Slope,
    Banking,
    Section(Option<f64>),
    Other,
}

fn strip_comment(line: &str) -> &str {
    match line.find('!') {
        Some(i) => &line[..i],
        None => line,
    }
}

/// Reads a CRG file's bytes into a surface (heights may contain NaN for missing data).
pub fn read(bytes: &[u8]) -> Result<Surface, CrgError> {
    // The header is text; find the data separator line (starts with "$$$$").
    let mut pos = 0usize;
    let mut line_no = 0usize;
    let mut section = String::new();
    let mut keys: Vec<(String, f64, usize)> = Vec::new();
    let mut encoding: Option<Encoding> = None;
    let mut channels: Vec<Channel> = Vec::new();
    let mut data_start = None;
    let mut saw_ct = false;
    let mut reference: Option<String> = None;
    while pos < bytes.len() {
        let end = bytes[pos..]
            .iter()
            .position(|&b| b == b'\n')
            .map_or(bytes.len(), |i| pos + i);
        line_no += 1;
        // ISO-8859-1: every byte is a character.
        let raw: String = bytes[pos..end].iter().map(|&b| b as char).collect();
        let line = raw.trim_end_matches('\r');
        pos = (end + 1).min(bytes.len());
        if line.starts_with("$$$$") {
            data_start = Some((pos, line_no));
            break;
        }
        if let Some(rest) = line.strip_prefix('$') {
            let kw = strip_comment(rest).trim().to_ascii_uppercase();
            if kw.starts_with('!') || kw.is_empty() {
                section.clear();
            } else {
                if kw == "CT" {
                    saw_ct = true;
                }
                section = kw;
            }
            continue;
        }
        if line.starts_with('*') {
            continue;
        }
        match section.as_str() {
            "ROAD_CRG" => {
                let body = strip_comment(line).trim();
                if body.is_empty() {
                    continue;
                }
                let Some((k, v)) = body.split_once('=') else {
                    return Err(CrgError::Header {
                        line: line_no,
                        msg: format!("expected KEY = value in $ROAD_CRG, got {body:?}"),
                    });
                };
                let key = k.trim().to_ascii_uppercase();
                let vt = v.trim();
                let value: f64 =
                    vt.replace(['d', 'D'], "e")
                        .parse()
                        .map_err(|_| CrgError::Header {
                            line: line_no,
                            msg: format!("{key}: expected a number, got {vt:?}"),
                        })?;
                if !value.is_finite() {
                    return Err(CrgError::Header {
                        line: line_no,
                        msg: format!("{key}: expected a finite number, got {vt:?}"),
                    });
                }
                keys.push((key, value, line_no));
            }
            "KD_DEFINITION" => {
                let body = strip_comment(line).trim();
                if let Some(fmt) = body.strip_prefix("#:") {
                    encoding = Some(Encoding::parse(fmt).ok_or_else(|| CrgError::Header {
                        line: line_no,
                        msg: format!(
                            "unknown data format {fmt:?}: expected KRBI, KDBI, LRFI or LDFI"
                        ),
                    })?);
                } else if let Some(d) = body.strip_prefix("D:") {
                    channels.push(parse_channel(d, line_no)?);
                }
            }
            "ROAD_CRG_FILE" => {
                let body = strip_comment(line).trim();
                if reference.is_none() && !body.is_empty() {
                    reference = Some(body.to_string());
                }
            }
            _ => {}
        }
    }
    let _ = saw_ct;
    if let (None, Some(r)) = (data_start, &reference) {
        return Err(CrgError::Reference(r.clone()));
    }
    let Some((data_pos, sep_line)) = data_start else {
        return Err(CrgError::Missing {
            what: "data separator line ($$$$...) after the header".into(),
        });
    };
    if channels.is_empty() {
        return Err(CrgError::Missing {
            what: "$KD_Definition with D: channel lines".into(),
        });
    }
    let key = |name: &str| {
        keys.iter()
            .rev()
            .find(|(k, _, _)| k == name)
            .map(|(_, v, _)| *v)
    };
    let du = key("REFERENCE_LINE_INCREMENT").ok_or_else(|| CrgError::Missing {
        what: "REFERENCE_LINE_INCREMENT in $ROAD_CRG".into(),
    })?;
    if du <= 0.0 {
        return Err(CrgError::Inconsistent(format!(
            "REFERENCE_LINE_INCREMENT must be > 0, got {du}"
        )));
    }
    let encoding = encoding.unwrap_or(Encoding::Krbi);
    let n_ch = channels.len();
    // Data values.
    let values = match encoding {
        Encoding::Krbi | Encoding::Kdbi => read_binary(&bytes[data_pos..], encoding),
        Encoding::Lrfi | Encoding::Ldfi => read_text(&bytes[data_pos..], encoding, n_ch, sep_line)?,
    };
    let u0 = key("REFERENCE_LINE_START_U").unwrap_or(0.0);
    let nu = match key("REFERENCE_LINE_END_U") {
        Some(u1) => {
            let n = (u1 - u0) / du;
            if n < -1e-6 || (n - n.round()).abs() > 1e-3 * n.abs().max(1.0) {
                return Err(CrgError::Inconsistent(format!(
                    "REFERENCE_LINE_END_U − START_U = {} is not a whole number of increments {du}",
                    u1 - u0
                )));
            }
            n.round() as usize + 1
        }
        None => {
            // Rows held, ignoring NaN padding of a binary block.
            let mut rows = values.len() / n_ch;
            while rows > 1
                && values[(rows - 1) * n_ch..rows * n_ch]
                    .iter()
                    .all(|v| v.is_nan())
            {
                let padding_bytes = (values.len() - (rows - 1) * n_ch) * encoding.field().0;
                if matches!(encoding, Encoding::Krbi | Encoding::Kdbi) && padding_bytes < 80 {
                    rows -= 1;
                } else {
                    break;
                }
            }
            rows
        }
    };
    let expected = nu * n_ch;
    if values.len() < expected {
        let at = match encoding {
            Encoding::Krbi | Encoding::Kdbi => format!(
                " (data block of {} bytes from offset {data_pos})",
                bytes.len() - data_pos
            ),
            _ => String::new(),
        };
        return Err(CrgError::Truncated {
            expected,
            found: values.len(),
            rows: nu,
            channels: n_ch,
            at,
        });
    }
    if matches!(encoding, Encoding::Lrfi | Encoding::Ldfi) && values.len() > expected {
        return Err(CrgError::Inconsistent(format!(
            "data block holds {} values, the header describes {expected} ({nu} rows × {n_ch} channels)",
            values.len()
        )));
    }
    // Lateral positions.
    let sections: Vec<(usize, Option<f64>)> = channels
        .iter()
        .enumerate()
        .filter_map(|(i, c)| match c {
            Channel::Section(v) => Some((i, *v)),
            _ => None,
        })
        .collect();
    if sections.is_empty() {
        return Err(CrgError::Missing {
            what: "long section channels (D:long section ...)".into(),
        });
    }
    let explicit = sections.iter().filter(|(_, v)| v.is_some()).count();
    if explicit != 0 && explicit != sections.len() {
        return Err(CrgError::Inconsistent(
            "numbered and 'at v =' long sections are mixed".into(),
        ));
    }
    let nv = sections.len();
    let mut order: Vec<(f64, usize)>;
    if explicit > 0 {
        order = sections.iter().map(|(i, v)| (v.unwrap(), *i)).collect();
        order.sort_by(|a, b| a.0.total_cmp(&b.0));
        if order.windows(2).any(|w| w[1].0 - w[0].0 <= 0.0) {
            return Err(CrgError::Inconsistent(
                "two long sections at the same v".into(),
            ));
        }
    } else {
        let right = key("LONG_SECTION_V_RIGHT");
        let left = key("LONG_SECTION_V_LEFT");
        let inc = key("LONG_SECTION_V_INCREMENT");
        let (v_right, dv) = match (right, left, inc) {
            (Some(r), Some(l), inc) => {
                let dv = if nv > 1 {
                    (l - r) / (nv - 1) as f64
                } else {
                    0.0
                };
                if nv > 1 && dv <= 0.0 {
                    return Err(CrgError::Inconsistent(format!(
                        "LONG_SECTION_V_LEFT ({l}) must exceed LONG_SECTION_V_RIGHT ({r})"
                    )));
                }
                if let Some(inc) = inc
                    && nv > 1
                    && (inc - dv).abs() > 1e-6 * dv.abs().max(1.0)
                {
                    return Err(CrgError::Inconsistent(format!(
                        "{nv} long sections from v = {r} to {l} are {dv} apart, but LONG_SECTION_V_INCREMENT = {inc}"
                    )));
                }
                (r, dv)
            }
            (r, l, Some(inc)) => {
                if inc <= 0.0 {
                    return Err(CrgError::Inconsistent(format!(
                        "LONG_SECTION_V_INCREMENT must be > 0, got {inc}"
                    )));
                }
                let span = inc * (nv - 1) as f64;
                let r = match (r, l) {
                    (Some(r), _) => r,
                    (None, Some(l)) => l - span,
                    // Centred on the reference line (MATLAB and most readers).
                    _ => -0.5 * span,
                };
                (r, inc)
            }
            _ => {
                return Err(CrgError::Missing {
                    what: "LONG_SECTION_V_INCREMENT or LONG_SECTION_V_RIGHT/LEFT in $ROAD_CRG"
                        .into(),
                });
            }
        };
        order = sections
            .iter()
            .enumerate()
            .map(|(k, (i, _))| (v_right + dv * k as f64, *i))
            .collect();
    }
    let v_m: Vec<f64> = order.iter().map(|(v, _)| *v).collect();
    let ch_index = |want: &Channel| channels.iter().position(|c| c == want);
    let slope = ch_index(&Channel::Slope);
    let banking = ch_index(&Channel::Banking);
    let z0_ref = key("REFERENCE_LINE_START_Z").unwrap_or(0.0);
    let mut z_m = Vec::with_capacity(nu * nv);
    let mut z_ref = z0_ref;
    let mut prev_slope = None::<f64>;
    for iu in 0..nu {
        let row = &values[iu * n_ch..(iu + 1) * n_ch];
        if let Some(s) = slope {
            let sl = if row[s].is_nan() { 0.0 } else { row[s] };
            if let Some(p) = prev_slope {
                z_ref += 0.5 * (p + sl) * du;
            }
            prev_slope = Some(sl);
        }
        let bank = banking.map_or(0.0, |b| if row[b].is_nan() { 0.0 } else { row[b] });
        for (v, i) in &order {
            let z = row[*i];
            let add = z_ref + bank * v;
            z_m.push((z + add) as f32);
        }
    }
    Ok(Surface {
        u0_m: u0,
        du_m: du,
        nu,
        v_m,
        z_m,
    })
}

fn parse_channel(d: &str, line: usize) -> Result<Channel, CrgError> {
    let name = d
        .split(',')
        .next()
        .unwrap_or("")
        .trim()
        .to_ascii_lowercase();
    if name == "reference line phi" {
        return Ok(Channel::Phi);
    }
    if name == "reference line slope" {
        return Ok(Channel::Slope);
    }
    if name == "reference line banking" {
        return Ok(Channel::Banking);
    }
    if let Some(rest) = name.strip_prefix("long section at v") {
        let v = rest.trim().trim_start_matches('=').trim();
        let v: f64 = v.parse().map_err(|_| CrgError::Header {
            line,
            msg: format!("long section at v: expected a number, got {v:?}"),
        })?;
        return Ok(Channel::Section(Some(v)));
    }
    if name.starts_with("long section") {
        return Ok(Channel::Section(None));
    }
    Ok(Channel::Other)
}

fn read_binary(data: &[u8], enc: Encoding) -> Vec<f64> {
    match enc {
        Encoding::Krbi => data
            .chunks_exact(4)
            .map(|c| f32::from_be_bytes([c[0], c[1], c[2], c[3]]) as f64)
            .collect(),
        _ => data
            .chunks_exact(8)
            .map(|c| f64::from_be_bytes(c.try_into().expect("chunks of 8")))
            .collect(),
    }
}

fn read_text(
    data: &[u8],
    enc: Encoding,
    n_ch: usize,
    sep_line: usize,
) -> Result<Vec<f64>, CrgError> {
    let (width, per_line) = enc.field();
    let text: String = data.iter().map(|&b| b as char).collect();
    let mut values = Vec::new();
    let mut in_row = 0usize; // channels read of the current row
    for (k, raw) in text.split('\n').enumerate() {
        let line_no = sep_line + 1 + k;
        let line = raw.trim_end_matches('\r');
        if line.trim().is_empty() {
            continue;
        }
        let want = (n_ch - in_row).min(per_line);
        let chars: Vec<char> = line.chars().collect();
        for f in 0..want {
            let a = f * width;
            if a >= chars.len() {
                return Err(CrgError::BadField {
                    line: line_no,
                    field: f + 1,
                    text: String::new(),
                });
            }
            let field: String = chars[a..(a + width).min(chars.len())].iter().collect();
            values.push(parse_text_field(&field).ok_or(CrgError::BadField {
                line: line_no,
                field: f + 1,
                text: field.clone(),
            })?);
        }
        in_row = (in_row + want) % n_ch;
    }
    Ok(values)
}

/// A text field: NaN when it holds characters outside `[0-9+-.eEdD ]`; an error when it is
/// made of allowed characters but is not a number (e.g. empty).
fn parse_text_field(f: &str) -> Option<f64> {
    if f.chars().any(|c| {
        !(c.is_ascii_digit() || matches!(c, '+' | '-' | '.' | 'e' | 'E' | 'd' | 'D' | ' '))
    }) {
        return Some(f64::NAN);
    }
    f.trim().replace(['d', 'D'], "e").parse().ok()
}

/// Formats `x` into exactly `width` characters, as precisely as fits.
fn fixed_field(x: f64, width: usize) -> String {
    if x.is_nan() {
        return format!("{:>width$}", "*nan*");
    }
    for p in (1..width).rev() {
        let s = format!("{x:>width$.p$}");
        if s.len() <= width {
            return s;
        }
    }
    for p in (0..width).rev() {
        let s = format!("{x:>width$.p$e}");
        if s.len() <= width {
            return s;
        }
    }
    format!("{:>width$}", "*nan*")
}

/// Writes a surface as a CRG file. The surface must have at least 2 long sections; NaN
/// heights are written as missing values.
pub fn write(surface: &Surface, encoding: Encoding, comment: &str) -> Result<Vec<u8>, CrgError> {
    let nv = surface.nv();
    if nv < 2 {
        return Err(CrgError::Write(
            "OpenCRG needs at least 2 long sections (give the road a width)".into(),
        ));
    }
    if surface.nu < 2 {
        return Err(CrgError::Write(
            "OpenCRG needs at least 2 stations along u".into(),
        ));
    }
    // Snap to whole millimetres (as checkers expect) only what already is one up to
    // round-off; anything else is written exactly so the geometry never changes.
    let mm = |x: f64| {
        let r = (x * 1000.0).round() / 1000.0;
        if (x - r).abs() < 1e-7 { r } else { x }
    };
    let mut h = String::new();
    h.push_str("$CT\n");
    for l in comment.lines() {
        let l: String = l.chars().filter(|c| !matches!(c, '$')).take(72).collect();
        h.push_str(&l);
        h.push('\n');
    }
    h.push_str("written by vpg (profiles::crg)\n");
    h.push_str("$ROAD_CRG\n");
    let u0 = mm(surface.u0_m);
    let du = mm(surface.du_m);
    if du <= 0.0 {
        return Err(CrgError::Write(format!(
            "u increment {} m rounds to 0 mm",
            surface.du_m
        )));
    }
    let u1 = u0 + du * (surface.nu - 1) as f64;
    let kv = |h: &mut String, k: &str, v: f64| {
        let text = if (v * 1e6 - (v * 1e6).round()).abs() < 1e-6 {
            format!("{v:.6}")
        } else {
            format!("{v:.15e}")
        };
        h.push_str(&format!("{k:<25}= {text}\n"))
    };
    kv(&mut h, "REFERENCE_LINE_START_U", u0);
    kv(&mut h, "REFERENCE_LINE_END_U", mm(u1));
    kv(&mut h, "REFERENCE_LINE_INCREMENT", du);
    let v_right = mm(surface.v_m[0]);
    let v_left = mm(surface.v_m[nv - 1]);
    let regular = surface.is_regular();
    kv(&mut h, "LONG_SECTION_V_RIGHT", v_right);
    kv(&mut h, "LONG_SECTION_V_LEFT", v_left);
    if regular {
        kv(
            &mut h,
            "LONG_SECTION_V_INCREMENT",
            mm((v_left - v_right) / (nv - 1) as f64),
        );
    }
    h.push_str("$\n$KD_Definition\n");
    h.push_str(&format!("#:{}\n", encoding.name()));
    for (i, v) in surface.v_m.iter().enumerate() {
        if regular {
            h.push_str(&format!("D:long section {},m\n", i + 1));
        } else {
            h.push_str(&format!("D:long section at v = {:.3},m\n", mm(*v)));
        }
    }
    h.push_str("$\n");
    h.push_str(&"$".repeat(72));
    h.push('\n');
    let mut out: Vec<u8> = h.into_bytes();
    match encoding {
        Encoding::Krbi | Encoding::Kdbi => {
            let start = out.len();
            for z in &surface.z_m {
                if encoding == Encoding::Krbi {
                    out.extend_from_slice(&z.to_be_bytes());
                } else {
                    out.extend_from_slice(&(*z as f64).to_be_bytes());
                }
            }
            while !(out.len() - start).is_multiple_of(80) {
                if encoding == Encoding::Krbi {
                    out.extend_from_slice(&f32::NAN.to_be_bytes());
                } else {
                    out.extend_from_slice(&f64::NAN.to_be_bytes());
                }
            }
        }
        Encoding::Lrfi | Encoding::Ldfi => {
            let (width, per_line) = encoding.field();
            let mut s = String::new();
            for iu in 0..surface.nu {
                for chunk in surface.z_m[iu * nv..(iu + 1) * nv].chunks(per_line) {
                    for z in chunk {
                        s.push_str(&fixed_field(*z as f64, width));
                    }
                    s.push('\n');
                }
            }
            out.extend_from_slice(s.as_bytes());
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Surface {
        let (nu, v_m) = (57, vec![-1.0, -0.5, 0.0, 0.5, 1.0]);
        let mut z_m = Vec::new();
        for iu in 0..nu {
            for (iv, v) in v_m.iter().enumerate() {
                let z = 0.01 * (iu as f64 * 0.37).sin() + 0.003 * v - 0.5e-3 * iv as f64;
                z_m.push(z as f32);
            }
        }
        z_m[7] = f32::NAN;
        Surface {
            u0_m: 12.0,
            du_m: 0.05,
            nu,
            v_m,
            z_m,
        }
    }

    fn same(a: &Surface, b: &Surface, tol: f32) {
        assert_eq!(a.nu, b.nu);
        assert!((a.u0_m - b.u0_m).abs() < 1e-9 && (a.du_m - b.du_m).abs() < 1e-12);
        assert_eq!(a.v_m.len(), b.v_m.len());
        for (x, y) in a.v_m.iter().zip(&b.v_m) {
            assert!((x - y).abs() < 1e-9);
        }
        for (i, (x, y)) in a.z_m.iter().zip(&b.z_m).enumerate() {
            assert!(x.is_nan() == y.is_nan(), "NaN at {i}");
            if !x.is_nan() {
                assert!((x - y).abs() <= tol, "{i}: {x} vs {y}");
            }
        }
    }

    #[test]
    fn round_trips_in_all_four_encodings() {
        let s = sample();
        for (enc, tol) in [
            (Encoding::Krbi, 0.0),
            (Encoding::Kdbi, 0.0),
            (Encoding::Lrfi, 1e-7),
            (Encoding::Ldfi, 1e-9),
        ] {
            let bytes = write(&s, enc, "round trip").unwrap();
            let back = read(&bytes).unwrap();
            same(&s, &back, tol);
            if matches!(enc, Encoding::Krbi | Encoding::Kdbi) {
                let sep = bytes
                    .windows(73)
                    .position(|w| w == format!("{}\n", "$".repeat(72)).as_bytes())
                    .unwrap();
                assert_eq!((bytes.len() - sep - 73) % 80, 0, "{enc:?} padding");
            }
        }
        // Irregular sections are written as 'long section at v'.
        let mut irr = sample();
        irr.v_m = vec![-1.5, -1.25, 0.0, 1.25, 1.5];
        let back = read(&write(&irr, Encoding::Lrfi, "").unwrap()).unwrap();
        same(&irr, &back, 1e-7);
    }

    #[test]
    fn spacings_off_the_millimetre_grid_are_kept_exactly() {
        let mut s = sample();
        s.du_m = 0.0125;
        s.u0_m = 1.0 / 3.0;
        let back = read(&write(&s, Encoding::Krbi, "").unwrap()).unwrap();
        assert!((back.du_m - 0.0125).abs() < 1e-15 && (back.u0_m - 1.0 / 3.0).abs() < 1e-14);
    }

    #[test]
    fn header_lines_fit_72_bytes() {
        let bytes = write(&sample(), Encoding::Krbi, &"x".repeat(200)).unwrap();
        let sep = bytes.windows(4).position(|w| w == b"$$$$").unwrap();
        for line in bytes[..sep].split(|b| *b == b'\n') {
            assert!(line.len() <= 72, "{}", String::from_utf8_lossy(line));
        }
    }

    #[test]
    fn bad_files_get_clear_errors() {
        let good = write(&sample(), Encoding::Krbi, "").unwrap();
        // Truncated binary block.
        let cut = &good[..good.len() - 400];
        let e = read(cut).unwrap_err();
        assert!(
            matches!(e, CrgError::Truncated { expected: 285, .. }),
            "{e}"
        );
        // Missing increment.
        let text =
            String::from_utf8_lossy(&write(&sample(), Encoding::Lrfi, "").unwrap()).into_owned();
        let no_inc: String = text
            .lines()
            .filter(|l| !l.starts_with("REFERENCE_LINE_INCREMENT"))
            .map(|l| format!("{l}\n"))
            .collect();
        assert!(matches!(
            read(no_inc.as_bytes()),
            Err(CrgError::Missing { .. })
        ));
        // Non-numeric header value, with its line.
        let bad = text.replace(
            "REFERENCE_LINE_INCREMENT = 0.050000",
            "REFERENCE_LINE_INCREMENT = fast",
        );
        let e = read(bad.as_bytes()).unwrap_err();
        assert!(matches!(e, CrgError::Header { line: 6, .. }), "{e}");
        // Inconsistent counts: v increment disagrees with the v range.
        let bad = text.replace(
            "LONG_SECTION_V_INCREMENT = 0.500000",
            "LONG_SECTION_V_INCREMENT = 0.400000",
        );
        assert!(matches!(
            read(bad.as_bytes()),
            Err(CrgError::Inconsistent(_))
        ));
        // Extra data rows in a text file.
        let extra = format!("{text} 0.0000000 0.0000000 0.0000000 0.0000000 0.0000000\n");
        assert!(matches!(
            read(extra.as_bytes()),
            Err(CrgError::Inconsistent(_))
        ));
        // No separator.
        assert!(matches!(
            read(b"$CT\nhello\n"),
            Err(CrgError::Missing { .. })
        ));
        // A malformed numeric field in the data.
        let bad = text.replacen(" 0.0", " 0+.+", 1);
        let _ = read(bad.as_bytes()); // either parsed or a BadField, never a panic
    }

    #[test]
    fn minimalist_header_centres_v_and_reads_missing_fields() {
        let f = "$CT\nminimal\n$ROAD_CRG\nREFERENCE_LINE_INCREMENT = 1.0\nLONG_SECTION_V_INCREMENT = 0.50\n$\n$KD_Definition\n#:LRFI\nD:long section 1,m\nD:long section 2,m\nD:long section 3,m\n$\n$$$$\n 0.0000000 0.0111111 0.0222222\n *missing*-0.0111111 0.0000000\n";
        let s = read(f.as_bytes()).unwrap();
        assert_eq!(s.v_m, vec![-0.5, 0.0, 0.5]);
        assert_eq!(s.nu, 2);
        assert!(s.z_m[3].is_nan());
        assert!((s.z_m[4] + 0.0111111).abs() < 1e-7);
    }
}
