//! The object dictionary of a CANopen node (CiA 301): every object the node exposes, by
//! index and sub-index, with its data type, access, PDO-mappability, value and limits.
//!
//! Built at configure time (by code, or from an EDS/DCF with [`crate::eds`]); afterwards an
//! entry is addressed by its [`EntryId`] (a stable position, looked up once) and read or
//! written in place: fixed-size entries (everything a PDO can map) hold their value inline,
//! so [`ObjectDictionary::read_at`] / [`ObjectDictionary::write_at`] never touch the heap.
//! Only strings and domains own a `Vec`, and they are never PDO-mapped.
//!
//! The SDO server ([`crate::sdo`]) checks access, length and limits through
//! [`ObjectDictionary::sdo_read`] / [`ObjectDictionary::sdo_write`], which answer with the
//! CiA 301 abort code of the failure.

use crate::sdo_abort::SdoAbort;

/// CiA 301 data types (the numbers are the EDS `DataType` codes).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum DataType {
    Boolean,
    Integer8,
    Integer16,
    Integer32,
    Integer64,
    Unsigned8,
    Unsigned16,
    Unsigned32,
    Unsigned64,
    Real32,
    Real64,
    VisibleString,
    OctetString,
    Domain,
}

impl DataType {
    /// The EDS / CiA 301 data type index (0x0001..).
    pub fn code(self) -> u16 {
        match self {
            DataType::Boolean => 0x0001,
            DataType::Integer8 => 0x0002,
            DataType::Integer16 => 0x0003,
            DataType::Integer32 => 0x0004,
            DataType::Unsigned8 => 0x0005,
            DataType::Unsigned16 => 0x0006,
            DataType::Unsigned32 => 0x0007,
            DataType::Real32 => 0x0008,
            DataType::VisibleString => 0x0009,
            DataType::OctetString => 0x000A,
            DataType::Domain => 0x000F,
            DataType::Real64 => 0x0011,
            DataType::Integer64 => 0x0015,
            DataType::Unsigned64 => 0x001B,
        }
    }

    pub fn from_code(code: u16) -> Option<Self> {
        Some(match code {
            0x0001 => DataType::Boolean,
            0x0002 => DataType::Integer8,
            0x0003 => DataType::Integer16,
            0x0004 => DataType::Integer32,
            0x0005 => DataType::Unsigned8,
            0x0006 => DataType::Unsigned16,
            0x0007 => DataType::Unsigned32,
            0x0008 => DataType::Real32,
            0x0009 => DataType::VisibleString,
            0x000A => DataType::OctetString,
            0x000F => DataType::Domain,
            0x0011 => DataType::Real64,
            0x0015 => DataType::Integer64,
            0x001B => DataType::Unsigned64,
            _ => return None,
        })
    }

    /// Size in bytes of a fixed-size type; `None` for strings and domains.
    pub fn size_bytes(self) -> Option<usize> {
        Some(match self {
            DataType::Boolean | DataType::Integer8 | DataType::Unsigned8 => 1,
            DataType::Integer16 | DataType::Unsigned16 => 2,
            DataType::Integer32 | DataType::Unsigned32 | DataType::Real32 => 4,
            DataType::Integer64 | DataType::Unsigned64 | DataType::Real64 => 8,
            DataType::VisibleString | DataType::OctetString | DataType::Domain => return None,
        })
    }

    pub fn is_signed(self) -> bool {
        matches!(
            self,
            DataType::Integer8 | DataType::Integer16 | DataType::Integer32 | DataType::Integer64
        )
    }

    pub fn is_integer(self) -> bool {
        matches!(
            self,
            DataType::Boolean
                | DataType::Integer8
                | DataType::Integer16
                | DataType::Integer32
                | DataType::Integer64
                | DataType::Unsigned8
                | DataType::Unsigned16
                | DataType::Unsigned32
                | DataType::Unsigned64
        )
    }

    /// The smallest and largest value of an integer type.
    pub fn range(self) -> Option<(i128, i128)> {
        let bits = self.size_bytes()? as u32 * 8;
        if !self.is_integer() {
            return None;
        }
        Some(if self == DataType::Boolean {
            (0, 1)
        } else if self.is_signed() {
            (-(1i128 << (bits - 1)), (1i128 << (bits - 1)) - 1)
        } else {
            (0, (1i128 << bits) - 1)
        })
    }
}

/// Access rights (EDS `AccessType`). `rwr` / `rww` are read-write, mappable into a TPDO /
/// RPDO respectively; `const` is read-only and never changes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Access {
    Ro,
    Wo,
    Rw,
    Rwr,
    Rww,
    Const,
}

impl Access {
    pub fn readable(self) -> bool {
        self != Access::Wo
    }
    pub fn writable(self) -> bool {
        matches!(self, Access::Wo | Access::Rw | Access::Rwr | Access::Rww)
    }
    /// The EDS spelling.
    pub fn as_str(self) -> &'static str {
        match self {
            Access::Ro => "ro",
            Access::Wo => "wo",
            Access::Rw => "rw",
            Access::Rwr => "rwr",
            Access::Rww => "rww",
            Access::Const => "const",
        }
    }
    /// Parses the EDS spelling (case-insensitive).
    pub fn parse(s: &str) -> Option<Self> {
        Some(match s.trim().to_ascii_lowercase().as_str() {
            "ro" => Access::Ro,
            "wo" => Access::Wo,
            "rw" => Access::Rw,
            "rwr" => Access::Rwr,
            "rww" => Access::Rww,
            "const" => Access::Const,
            _ => return None,
        })
    }
}

/// Object code (EDS `ObjectType`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ObjectKind {
    /// A single value at sub-index 0.
    Var,
    /// Sub 0 = number of entries, subs 1.. of one type.
    Array,
    /// Sub 0 = highest sub-index, subs of any type.
    Record,
}

impl ObjectKind {
    pub fn code(self) -> u8 {
        match self {
            ObjectKind::Var => 0x7,
            ObjectKind::Array => 0x8,
            ObjectKind::Record => 0x9,
        }
    }
    pub fn from_code(c: u8) -> Option<Self> {
        Some(match c {
            0x7 => ObjectKind::Var,
            0x8 => ObjectKind::Array,
            0x9 => ObjectKind::Record,
            _ => return None,
        })
    }
}

/// A value of a typed entry, for building and inspecting the dictionary (not for the loop:
/// there, use [`ObjectDictionary::read_at`] / [`ObjectDictionary::write_at`] on bytes).
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    /// Any integer type (bool as 0/1), within the entry type's range.
    Int(i128),
    Real(f64),
    /// Strings and domains: the raw bytes.
    Bytes(Vec<u8>),
}

/// Inline storage of a fixed-size value (at most 8 bytes, little endian), or owned bytes.
#[derive(Debug, Clone, PartialEq, Eq)]
enum Storage {
    Fixed([u8; 8]),
    Var(Vec<u8>),
}

/// One sub-entry of the dictionary.
#[derive(Debug, Clone, PartialEq)]
pub struct Entry {
    pub index: u16,
    pub sub: u8,
    /// The EDS `ParameterName`.
    pub name: String,
    pub data_type: DataType,
    pub access: Access,
    pub pdo_mappable: bool,
    /// Inclusive limits an SDO write must respect (EDS `LowLimit` / `HighLimit`).
    pub low_limit: Option<i128>,
    pub high_limit: Option<i128>,
    value: Storage,
    default: Storage,
}

impl Entry {
    /// A new entry whose value and default are `value`.
    pub fn new(
        index: u16,
        sub: u8,
        name: &str,
        data_type: DataType,
        access: Access,
        value: Value,
    ) -> Result<Self, OdError> {
        let storage = encode_value(index, sub, data_type, &value)?;
        Ok(Self {
            index,
            sub,
            name: name.to_string(),
            data_type,
            access,
            pdo_mappable: false,
            low_limit: None,
            high_limit: None,
            value: storage.clone(),
            default: storage,
        })
    }
    pub fn mappable(mut self) -> Self {
        self.pdo_mappable = true;
        self
    }
    pub fn limits(mut self, low: i128, high: i128) -> Self {
        self.low_limit = Some(low);
        self.high_limit = Some(high);
        self
    }
    /// The value's bytes, little endian as on the wire.
    pub fn bytes(&self) -> &[u8] {
        match &self.value {
            Storage::Fixed(b) => &b[..self.data_type.size_bytes().unwrap_or(0)],
            Storage::Var(v) => v,
        }
    }
    pub fn default_bytes(&self) -> &[u8] {
        match &self.default {
            Storage::Fixed(b) => &b[..self.data_type.size_bytes().unwrap_or(0)],
            Storage::Var(v) => v,
        }
    }
    /// The value, typed.
    pub fn value(&self) -> Value {
        decode_value(self.data_type, self.bytes())
    }
    pub fn default_value(&self) -> Value {
        decode_value(self.data_type, self.default_bytes())
    }
    /// Sets the default too (a DCF's configured value becomes the device's value).
    pub fn set_default(&mut self, v: Value) -> Result<(), OdError> {
        self.default = encode_value(self.index, self.sub, self.data_type, &v)?;
        Ok(())
    }
    /// Size in bits as a PDO mapping entry states it.
    pub fn bit_len(&self) -> Option<u8> {
        self.data_type.size_bytes().map(|n| (n * 8) as u8)
    }
}

/// Metadata of an object (all its sub-entries share the index).
#[derive(Debug, Clone, PartialEq)]
pub struct Object {
    pub index: u16,
    pub name: String,
    pub kind: ObjectKind,
}

/// Why the dictionary could not be built or changed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum OdError {
    #[error("object {index:#06x} sub {sub}: {what}")]
    BadValue { index: u16, sub: u8, what: String },
    #[error("object {index:#06x} sub {sub} is defined twice")]
    Duplicate { index: u16, sub: u8 },
    #[error("object {index:#06x} sub {sub}: no such entry")]
    Missing { index: u16, sub: u8 },
    #[error("sub-entry {index:#06x} sub {sub} has no object {index:#06x}")]
    NoObject { index: u16, sub: u8 },
}

/// A stable handle of one entry (valid for the dictionary that returned it).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct EntryId(u32);

/// The object dictionary of one node. Two dictionaries are equal when they hold the same
/// objects and entries, whatever the order they were added in.
#[derive(Debug, Clone, Default)]
pub struct ObjectDictionary {
    objects: Vec<Object>,
    entries: Vec<Entry>,
    /// (index, sub, position in `entries`), sorted: lookups by binary search, no hashing.
    sorted: Vec<(u16, u8, u32)>,
}

impl PartialEq for ObjectDictionary {
    fn eq(&self, other: &Self) -> bool {
        self.objects == other.objects
            && self.len() == other.len()
            && self.entries().zip(other.entries()).all(|(a, b)| a == b)
    }
}

fn encode_value(index: u16, sub: u8, t: DataType, v: &Value) -> Result<Storage, OdError> {
    let bad = |what: String| OdError::BadValue { index, sub, what };
    match (t.size_bytes(), v) {
        (None, Value::Bytes(b)) => Ok(Storage::Var(b.clone())),
        (None, _) => Err(bad(format!("{t:?} takes bytes, not {v:?}"))),
        (Some(n), Value::Int(x)) if t.is_integer() => {
            let (lo, hi) = t.range().expect("integer");
            if *x < lo || *x > hi {
                return Err(bad(format!("{x} is outside {t:?} ({lo}..={hi})")));
            }
            let mut b = [0u8; 8];
            b[..n].copy_from_slice(&(*x as i64).to_le_bytes()[..n]);
            if t == DataType::Unsigned64 {
                b.copy_from_slice(&(*x as u64).to_le_bytes());
            }
            Ok(Storage::Fixed(b))
        }
        (Some(_), Value::Real(x)) if t == DataType::Real32 => {
            let mut b = [0u8; 8];
            b[..4].copy_from_slice(&(*x as f32).to_le_bytes());
            Ok(Storage::Fixed(b))
        }
        (Some(_), Value::Real(x)) if t == DataType::Real64 => Ok(Storage::Fixed(x.to_le_bytes())),
        (Some(_), Value::Int(x)) if matches!(t, DataType::Real32 | DataType::Real64) => {
            encode_value(index, sub, t, &Value::Real(*x as f64))
        }
        (Some(n), Value::Bytes(b)) if b.len() == n => {
            let mut s = [0u8; 8];
            s[..n].copy_from_slice(b);
            Ok(Storage::Fixed(s))
        }
        _ => Err(bad(format!("{v:?} is not a {t:?}"))),
    }
}

/// Interprets little-endian bytes of type `t` (a short slice reads as zero-extended).
pub fn decode_value(t: DataType, b: &[u8]) -> Value {
    match t {
        DataType::Real32 => {
            let mut a = [0u8; 4];
            let n = b.len().min(4);
            a[..n].copy_from_slice(&b[..n]);
            Value::Real(f32::from_le_bytes(a) as f64)
        }
        DataType::Real64 => {
            let mut a = [0u8; 8];
            let n = b.len().min(8);
            a[..n].copy_from_slice(&b[..n]);
            Value::Real(f64::from_le_bytes(a))
        }
        _ if t.is_integer() => Value::Int(int_from_le(t, b)),
        _ => Value::Bytes(b.to_vec()),
    }
}

/// The integer of little-endian bytes of integer type `t`, sign-extended for signed types.
pub fn int_from_le(t: DataType, b: &[u8]) -> i128 {
    let n = t.size_bytes().unwrap_or(8).min(b.len()).min(8);
    let mut a = [0u8; 8];
    a[..n].copy_from_slice(&b[..n]);
    let u = u64::from_le_bytes(a);
    if t.is_signed() && n > 0 && n < 8 {
        let shift = 64 - 8 * n as u32;
        (((u << shift) as i64) >> shift) as i128
    } else if t.is_signed() {
        u as i64 as i128
    } else {
        u as i128
    }
}

impl ObjectDictionary {
    pub fn new() -> Self {
        Self::default()
    }

    /// Declares an object (before its entries).
    pub fn add_object(&mut self, index: u16, name: &str, kind: ObjectKind) -> Result<(), OdError> {
        if self.object(index).is_some() {
            return Err(OdError::Duplicate { index, sub: 0 });
        }
        let at = self.objects.partition_point(|o| o.index < index);
        self.objects.insert(
            at,
            Object {
                index,
                name: name.to_string(),
                kind,
            },
        );
        Ok(())
    }

    /// Adds one entry of a declared object; returns its handle.
    pub fn add_entry(&mut self, e: Entry) -> Result<EntryId, OdError> {
        let (index, sub) = (e.index, e.sub);
        if self.object(index).is_none() {
            return Err(OdError::NoObject { index, sub });
        }
        let at = self
            .sorted
            .partition_point(|&(i, s, _)| (i, s) < (index, sub));
        if self
            .sorted
            .get(at)
            .is_some_and(|&(i, s, _)| (i, s) == (index, sub))
        {
            return Err(OdError::Duplicate { index, sub });
        }
        let id = self.entries.len() as u32;
        self.entries.push(e);
        self.sorted.insert(at, (index, sub, id));
        Ok(EntryId(id))
    }

    /// A VAR object with its one entry at sub 0.
    pub fn add_var(&mut self, e: Entry) -> Result<EntryId, OdError> {
        let name = e.name.clone();
        self.add_object(e.index, &name, ObjectKind::Var)?;
        self.add_entry(e)
    }

    /// A RECORD (or ARRAY) object: sub 0 (u8, ro, = highest sub-index) and the given entries.
    pub fn add_record(
        &mut self,
        index: u16,
        name: &str,
        kind: ObjectKind,
        subs: Vec<Entry>,
    ) -> Result<(), OdError> {
        self.add_object(index, name, kind)?;
        let highest = subs.iter().map(|e| e.sub).max().unwrap_or(0);
        self.add_entry(Entry::new(
            index,
            0,
            "Highest sub-index supported",
            DataType::Unsigned8,
            Access::Ro,
            Value::Int(highest as i128),
        )?)?;
        for e in subs {
            if e.index != index {
                return Err(OdError::NoObject {
                    index: e.index,
                    sub: e.sub,
                });
            }
            self.add_entry(e)?;
        }
        Ok(())
    }

    pub fn object(&self, index: u16) -> Option<&Object> {
        self.objects
            .binary_search_by_key(&index, |o| o.index)
            .ok()
            .map(|k| &self.objects[k])
    }
    pub fn objects(&self) -> &[Object] {
        &self.objects
    }

    /// The handle of (index, sub). Allocation-free (binary search).
    pub fn id(&self, index: u16, sub: u8) -> Option<EntryId> {
        self.sorted
            .binary_search_by(|&(i, s, _)| (i, s).cmp(&(index, sub)))
            .ok()
            .map(|k| EntryId(self.sorted[k].2))
    }
    pub fn entry(&self, id: EntryId) -> &Entry {
        &self.entries[id.0 as usize]
    }
    pub fn entry_mut(&mut self, id: EntryId) -> &mut Entry {
        &mut self.entries[id.0 as usize]
    }
    pub fn get(&self, index: u16, sub: u8) -> Option<&Entry> {
        self.id(index, sub).map(|id| self.entry(id))
    }
    pub fn get_mut(&mut self, index: u16, sub: u8) -> Option<&mut Entry> {
        self.id(index, sub).map(|id| self.entry_mut(id))
    }
    /// Every entry of `index`, in sub-index order.
    pub fn subs(&self, index: u16) -> impl Iterator<Item = &Entry> + '_ {
        let lo = self.sorted.partition_point(|&(i, _, _)| i < index);
        self.sorted[lo..]
            .iter()
            .take_while(move |&&(i, _, _)| i == index)
            .map(|&(_, _, k)| &self.entries[k as usize])
    }
    /// Every entry, in (index, sub) order.
    pub fn entries(&self) -> impl Iterator<Item = &Entry> + '_ {
        self.sorted
            .iter()
            .map(|&(_, _, k)| &self.entries[k as usize])
    }
    pub fn len(&self) -> usize {
        self.entries.len()
    }
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }
    /// Largest value of any entry, in bytes (sizes the SDO server's segment buffer).
    pub fn largest_value_bytes(&self) -> usize {
        self.entries
            .iter()
            .map(|e| e.bytes().len())
            .max()
            .unwrap_or(0)
    }

    /// Copies the value of a fixed-size entry into `out` (little endian); returns its
    /// length. Allocation-free; the loop's PDO codec reads mapped objects through this.
    pub fn read_at(&self, id: EntryId, out: &mut [u8]) -> usize {
        let b = self.entry(id).bytes();
        let n = b.len().min(out.len());
        out[..n].copy_from_slice(&b[..n]);
        n
    }

    /// Stores the bytes of a fixed-size entry without checks of access or limits (the
    /// device's own updates, and received PDOs whose mapping was checked at configure time).
    /// Allocation-free; returns false when the length does not match the type.
    pub fn write_at(&mut self, id: EntryId, bytes: &[u8]) -> bool {
        let e = self.entry_mut(id);
        match (&mut e.value, e.data_type.size_bytes()) {
            (Storage::Fixed(b), Some(n)) if bytes.len() == n => {
                b[..n].copy_from_slice(bytes);
                true
            }
            _ => false,
        }
    }

    /// Integer value of an entry (0 for a non-integer).
    pub fn int_at(&self, id: EntryId) -> i128 {
        let e = self.entry(id);
        int_from_le(e.data_type, e.bytes())
    }
    /// Sets an integer entry, wrapping into its width (the device's own updates).
    pub fn set_int_at(&mut self, id: EntryId, v: i128) -> bool {
        let e = self.entry(id);
        let Some(n) = e.data_type.size_bytes() else {
            return false;
        };
        let b = (v as u64).to_le_bytes();
        self.write_at(id, &b[..n])
    }

    /// Restores the defaults of every entry with an index in `range` (NMT reset node:
    /// 0x2000..=0x9FFF; reset communication: 0x1000..=0x1FFF). Allocation-free unless a
    /// string grew beyond its default's capacity.
    pub fn restore_defaults(&mut self, range: core::ops::RangeInclusive<u16>) {
        for e in &mut self.entries {
            if range.contains(&e.index) {
                match (&mut e.value, &e.default) {
                    (Storage::Fixed(v), Storage::Fixed(d)) => *v = *d,
                    (Storage::Var(v), Storage::Var(d)) => {
                        v.clear();
                        v.extend_from_slice(d);
                    }
                    (v, d) => *v = d.clone(),
                }
            }
        }
    }

    /// Sets a value by index (configure time), checked against the type.
    pub fn set(&mut self, index: u16, sub: u8, v: Value) -> Result<(), OdError> {
        let e = self
            .get_mut(index, sub)
            .ok_or(OdError::Missing { index, sub })?;
        e.value = encode_value(index, sub, e.data_type, &v)?;
        Ok(())
    }

    /// Resolves (index, sub) as an SDO access must: unknown object 0x06020000, unknown sub
    /// 0x06090011.
    pub fn sdo_lookup(&self, index: u16, sub: u8) -> Result<EntryId, SdoAbort> {
        match self.id(index, sub) {
            Some(id) => Ok(id),
            None if self.object(index).is_none() => Err(SdoAbort::OBJECT_DOES_NOT_EXIST),
            None => Err(SdoAbort::SUB_INDEX_DOES_NOT_EXIST),
        }
    }

    /// An SDO upload's view of an entry: its bytes, or the abort (write-only 0x06010001).
    pub fn sdo_read(&self, id: EntryId) -> Result<&[u8], SdoAbort> {
        let e = self.entry(id);
        if !e.access.readable() {
            return Err(SdoAbort::WRITE_ONLY);
        }
        Ok(e.bytes())
    }

    /// Checks an SDO download without storing it: read-only 0x06010002, a length that is
    /// not the type's 0x06070010, a value outside the limits 0x06090030 (the general codes:
    /// masters such as python-canopen test for these).
    pub fn sdo_check(&self, id: EntryId, data: &[u8]) -> Result<(), SdoAbort> {
        let e = self.entry(id);
        if !e.access.writable() {
            return Err(SdoAbort::READ_ONLY);
        }
        if let Some(n) = e.data_type.size_bytes() {
            if data.len() != n {
                return Err(SdoAbort::LENGTH_MISMATCH);
            }
            if e.data_type.is_integer() {
                let v = int_from_le(e.data_type, data);
                if e.data_type == DataType::Boolean && v > 1 {
                    return Err(SdoAbort::VALUE_OUT_OF_RANGE);
                }
                if e.low_limit.is_some_and(|lo| v < lo) || e.high_limit.is_some_and(|hi| v > hi) {
                    return Err(SdoAbort::VALUE_OUT_OF_RANGE);
                }
            }
        }
        Ok(())
    }

    /// A checked SDO download: [`Self::sdo_check`], then stored.
    pub fn sdo_write(&mut self, id: EntryId, data: &[u8]) -> Result<(), SdoAbort> {
        self.sdo_check(id, data)?;
        let e = self.entry_mut(id);
        match &mut e.value {
            Storage::Fixed(b) => b[..data.len()].copy_from_slice(data),
            Storage::Var(v) => {
                v.clear();
                v.extend_from_slice(data);
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn od() -> ObjectDictionary {
        let mut od = ObjectDictionary::new();
        od.add_var(
            Entry::new(
                0x1000,
                0,
                "Device type",
                DataType::Unsigned32,
                Access::Ro,
                Value::Int(0x0002_0192),
            )
            .unwrap(),
        )
        .unwrap();
        od.add_var(
            Entry::new(
                0x607A,
                0,
                "Target position",
                DataType::Integer32,
                Access::Rww,
                Value::Int(0),
            )
            .unwrap()
            .mappable()
            .limits(-1000, 1000),
        )
        .unwrap();
        od.add_record(
            0x1018,
            "Identity",
            ObjectKind::Record,
            vec![
                Entry::new(
                    0x1018,
                    1,
                    "Vendor-ID",
                    DataType::Unsigned32,
                    Access::Ro,
                    Value::Int(7),
                )
                .unwrap(),
            ],
        )
        .unwrap();
        od
    }

    #[test]
    fn lookup_read_write_and_aborts() {
        let mut od = od();
        assert_eq!(
            od.sdo_lookup(0x2000, 0),
            Err(SdoAbort::OBJECT_DOES_NOT_EXIST)
        );
        assert_eq!(
            od.sdo_lookup(0x1018, 2),
            Err(SdoAbort::SUB_INDEX_DOES_NOT_EXIST)
        );
        let dt = od.sdo_lookup(0x1000, 0).unwrap();
        assert_eq!(od.sdo_read(dt).unwrap(), &[0x92, 0x01, 0x02, 0x00]);
        assert_eq!(od.sdo_write(dt, &[0; 4]), Err(SdoAbort::READ_ONLY));
        let tp = od.id(0x607A, 0).unwrap();
        assert_eq!(od.sdo_write(tp, &[0; 2]), Err(SdoAbort::LENGTH_MISMATCH));
        assert_eq!(
            od.sdo_write(tp, &1001i32.to_le_bytes()),
            Err(SdoAbort::VALUE_OUT_OF_RANGE)
        );
        assert_eq!(
            od.sdo_write(tp, &(-1001i32).to_le_bytes()),
            Err(SdoAbort::VALUE_OUT_OF_RANGE)
        );
        od.sdo_write(tp, &(-1000i32).to_le_bytes()).unwrap();
        assert_eq!(od.int_at(tp), -1000);
        assert_eq!(od.get(0x1018, 0).unwrap().value(), Value::Int(1));
        // In-place access of a mapped entry.
        let mut buf = [0u8; 4];
        assert!(od.write_at(tp, &(-5i32).to_le_bytes()));
        assert_eq!(od.read_at(tp, &mut buf), 4);
        assert_eq!(i32::from_le_bytes(buf), -5);
        assert!(!od.write_at(tp, &[1, 2]));
    }

    #[test]
    fn values_are_checked_against_their_type() {
        assert!(Entry::new(1, 0, "x", DataType::Unsigned8, Access::Ro, Value::Int(256)).is_err());
        assert!(Entry::new(1, 0, "x", DataType::Integer8, Access::Ro, Value::Int(-128)).is_ok());
        let e = Entry::new(1, 0, "x", DataType::Integer16, Access::Ro, Value::Int(-2)).unwrap();
        assert_eq!(e.bytes(), &[0xFE, 0xFF]);
        assert_eq!(e.value(), Value::Int(-2));
        let e = Entry::new(
            1,
            0,
            "x",
            DataType::Unsigned64,
            Access::Ro,
            Value::Int(u64::MAX as i128),
        )
        .unwrap();
        assert_eq!(e.value(), Value::Int(u64::MAX as i128));
        let mut od = od();
        assert_eq!(
            od.add_var(
                Entry::new(
                    0x1000,
                    0,
                    "again",
                    DataType::Unsigned8,
                    Access::Ro,
                    Value::Int(0)
                )
                .unwrap()
            ),
            Err(OdError::Duplicate {
                index: 0x1000,
                sub: 0
            })
        );
        let subs: Vec<u8> = od.subs(0x1018).map(|e| e.sub).collect();
        assert_eq!(subs, [0, 1]);
    }
}
