//! CiA 301 SDO abort codes: what an SDO transfer ends with when it fails, and what the
//! object dictionary's access checks ([`crate::od`]) answer, so that the SDO server
//! ([`crate::sdo`]) sends them as they are.

use std::fmt;

/// A CiA 301 SDO abort code.
#[derive(Clone, Copy, PartialEq, Eq, Hash)]
pub struct SdoAbort(pub u32);

impl SdoAbort {
    pub const TOGGLE_NOT_ALTERNATED: SdoAbort = SdoAbort(0x0503_0000);
    pub const TIMEOUT: SdoAbort = SdoAbort(0x0504_0000);
    pub const BAD_COMMAND: SdoAbort = SdoAbort(0x0504_0001);
    pub const OUT_OF_MEMORY: SdoAbort = SdoAbort(0x0504_0005);
    pub const UNSUPPORTED_ACCESS: SdoAbort = SdoAbort(0x0601_0000);
    pub const WRITE_ONLY: SdoAbort = SdoAbort(0x0601_0001);
    pub const READ_ONLY: SdoAbort = SdoAbort(0x0601_0002);
    pub const OBJECT_DOES_NOT_EXIST: SdoAbort = SdoAbort(0x0602_0000);
    pub const CANNOT_MAP: SdoAbort = SdoAbort(0x0604_0041);
    pub const PDO_TOO_LONG: SdoAbort = SdoAbort(0x0604_0042);
    pub const GENERAL_PARAMETER_INCOMPATIBILITY: SdoAbort = SdoAbort(0x0604_0043);
    pub const LENGTH_MISMATCH: SdoAbort = SdoAbort(0x0607_0010);
    pub const LENGTH_TOO_HIGH: SdoAbort = SdoAbort(0x0607_0012);
    pub const LENGTH_TOO_LOW: SdoAbort = SdoAbort(0x0607_0013);
    pub const SUB_INDEX_DOES_NOT_EXIST: SdoAbort = SdoAbort(0x0609_0011);
    pub const VALUE_OUT_OF_RANGE: SdoAbort = SdoAbort(0x0609_0030);
    pub const VALUE_TOO_HIGH: SdoAbort = SdoAbort(0x0609_0031);
    pub const VALUE_TOO_LOW: SdoAbort = SdoAbort(0x0609_0032);
    pub const GENERAL: SdoAbort = SdoAbort(0x0800_0000);
    pub const DEVICE_STATE: SdoAbort = SdoAbort(0x0800_0022);

    pub fn code(self) -> u32 {
        self.0
    }

    /// The CiA 301 meaning.
    pub fn name(self) -> &'static str {
        match self.0 {
            0x0503_0000 => "toggle bit not alternated",
            0x0504_0000 => "SDO protocol timed out",
            0x0504_0001 => "client/server command specifier not valid or unknown",
            0x0504_0005 => "out of memory",
            0x0601_0000 => "unsupported access to an object",
            0x0601_0001 => "attempt to read a write only object",
            0x0601_0002 => "attempt to write a read only object",
            0x0602_0000 => "object does not exist in the object dictionary",
            0x0604_0041 => "object cannot be mapped to the PDO",
            0x0604_0042 => "number and length of mapped objects would exceed the PDO length",
            0x0604_0043 => "general parameter incompatibility",
            0x0607_0010 => "data type does not match, length of service parameter does not match",
            0x0607_0012 => "data type does not match, length of service parameter too high",
            0x0607_0013 => "data type does not match, length of service parameter too low",
            0x0609_0011 => "sub-index does not exist",
            0x0609_0030 => "invalid value for parameter",
            0x0609_0031 => "value of parameter written too high",
            0x0609_0032 => "value of parameter written too low",
            0x0800_0000 => "general error",
            0x0800_0020 => "data cannot be transferred or stored to the application",
            0x0800_0022 => "data cannot be transferred because of the present device state",
            _ => "unknown abort code",
        }
    }
}

impl fmt::Debug for SdoAbort {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "SdoAbort({:#010x} {})", self.0, self.name())
    }
}
impl fmt::Display for SdoAbort {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "abort {:#010x} ({})", self.0, self.name())
    }
}
