//! candump log format (`(1699999999.123456) vcan0 123#DEADBEEF`, `123##1DEADBEEF` for CAN FD
//! with the flags nibble after `##`), the format can-utils writes with `candump -l` and
//! replays with `canplayer`. Used to capture rig traffic and to decode it offline.

use crate::frame::Frame;
use std::fmt::Write;

/// One line of a candump log.
#[derive(Debug, Clone, PartialEq)]
pub struct LogLine {
    pub time_s: f64,
    pub iface: String,
    pub frame: Frame,
}

/// A line that is not candump log format.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("candump line {line}: {what}")]
pub struct CandumpError {
    pub line: usize,
    pub what: String,
}

/// Formats one frame as a candump log line (without newline).
pub fn format_line(time_s: f64, iface: &str, f: &Frame) -> String {
    let mut s = String::with_capacity(48);
    let _ = write!(s, "({time_s:.6}) {iface} {:03X}", f.id());
    if f.is_fd() {
        let _ = write!(s, "##{:X}", if f.is_brs() { 1 } else { 0 });
    } else {
        s.push('#');
    }
    for b in f.data() {
        let _ = write!(s, "{b:02X}");
    }
    s
}

/// Parses a candump log (empty lines skipped).
pub fn parse(text: &str) -> Result<Vec<LogLine>, CandumpError> {
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() {
            continue;
        }
        let err = |what: &str| CandumpError {
            line: i + 1,
            what: format!("{what} in {line:?}"),
        };
        let mut parts = line.split_whitespace();
        let ts = parts
            .next()
            .and_then(|t| t.strip_prefix('(')?.strip_suffix(')'))
            .and_then(|t| t.parse::<f64>().ok())
            .ok_or_else(|| err("expected a (seconds.micros) timestamp"))?;
        let iface = parts
            .next()
            .ok_or_else(|| err("expected an interface name"))?;
        let body = parts.next().ok_or_else(|| err("expected ID#DATA"))?;
        let (id_s, rest) = body
            .split_once('#')
            .ok_or_else(|| err("expected ID#DATA"))?;
        if id_s.len() != 3 {
            return Err(err("expected a 3-digit standard identifier"));
        }
        let id = u16::from_str_radix(id_s, 16).map_err(|_| err("bad identifier"))?;
        let (fd, brs, hex) = match rest.strip_prefix('#') {
            Some(r) => {
                let mut ch = r.chars();
                let flags = ch
                    .next()
                    .and_then(|c| c.to_digit(16))
                    .ok_or_else(|| err("expected an FD flags nibble after ##"))?;
                (true, flags & 1 != 0, ch.as_str())
            }
            None => (false, false, rest),
        };
        if hex.len() % 2 != 0 || hex.len() > 128 {
            return Err(err("odd or overlong data"));
        }
        // Byte pairs are sliced below: a non-ASCII character would split (found by fuzzing).
        if !hex.is_ascii() {
            return Err(err("bad data byte"));
        }
        let mut data = [0u8; 64];
        for k in 0..hex.len() / 2 {
            data[k] =
                u8::from_str_radix(&hex[2 * k..2 * k + 2], 16).map_err(|_| err("bad data byte"))?;
        }
        let n = hex.len() / 2;
        let frame = if fd {
            Frame::fd(id, &data[..n], brs)
        } else {
            Frame::classic(id, &data[..n])
        }
        .map_err(|e| err(&e.to_string()))?;
        out.push(LogLine {
            time_s: ts,
            iface: iface.to_string(),
            frame,
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_classic_and_fd() {
        let a = Frame::classic(0x123, &[0xDE, 0xAD, 0xBE, 0xEF]).unwrap();
        let b = Frame::fd(0x181, &[1, 2, 3, 4, 5, 6, 7, 8], true).unwrap();
        let la = format_line(1699999999.123456, "vcan0", &a);
        assert_eq!(la, "(1699999999.123456) vcan0 123#DEADBEEF");
        let lb = format_line(0.5, "vcan0", &b);
        assert_eq!(lb, "(0.500000) vcan0 181##10102030405060708");
        let parsed = parse(&format!("{la}\n\n{lb}\n")).unwrap();
        assert_eq!(parsed[0].frame, a);
        assert_eq!(parsed[1].frame, b);
        assert_eq!(parsed[0].iface, "vcan0");
        assert!((parsed[0].time_s - 1699999999.123456).abs() < 1e-6);
        let e = parse("(1.0) vcan0 181#0\n").unwrap_err();
        assert_eq!(e.line, 1);
        assert!(parse("vcan0 181#00").is_err());
        assert!(parse("(1.0) vcan0 181#001122334455667788").is_err());
    }
}
