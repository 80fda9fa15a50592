//! The CiA 402 drive state machine ("power drive system"), as the drive runs it and as the
//! controller reads it back from the statusword.
//!
//! Only in Operation enabled does a drive follow setpoints; the controller walks it there
//! with controlword 0x06 (shutdown → Ready to switch on), 0x07 (switch on → Switched on),
//! 0x0F (enable operation), and clears a fault with a rising edge of bit 7 (0x80).

/// Controlword values the controller sends.
pub mod controlword {
    pub const SHUTDOWN: u16 = 0x06;
    pub const SWITCH_ON: u16 = 0x07;
    pub const ENABLE_OPERATION: u16 = 0x0F;
    pub const DISABLE_VOLTAGE: u16 = 0x00;
    pub const QUICK_STOP: u16 = 0x02;
    pub const FAULT_RESET: u16 = 0x80;
}

/// The drive states of CiA 402.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DriveState {
    NotReadyToSwitchOn,
    SwitchOnDisabled,
    ReadyToSwitchOn,
    SwitchedOn,
    OperationEnabled,
    QuickStopActive,
    FaultReactionActive,
    Fault,
}

impl DriveState {
    /// The statusword bits that encode this state (bits 0..3, 5, 6), with bit 4
    /// "voltage enabled" set when the power stage is on.
    pub fn statusword(self) -> u16 {
        match self {
            DriveState::NotReadyToSwitchOn => 0x0000,
            DriveState::SwitchOnDisabled => 0x0040,
            DriveState::ReadyToSwitchOn => 0x0021,
            DriveState::SwitchedOn => 0x0033,
            DriveState::OperationEnabled => 0x0037,
            DriveState::QuickStopActive => 0x0017,
            DriveState::FaultReactionActive => 0x001F,
            DriveState::Fault => 0x0008,
        }
    }

    /// Decodes the state from a statusword with the CiA 402 masks.
    pub fn from_statusword(sw: u16) -> Option<DriveState> {
        Some(if sw & 0x4F == 0x00 {
            DriveState::NotReadyToSwitchOn
        } else if sw & 0x4F == 0x40 {
            DriveState::SwitchOnDisabled
        } else if sw & 0x6F == 0x21 {
            DriveState::ReadyToSwitchOn
        } else if sw & 0x6F == 0x23 {
            DriveState::SwitchedOn
        } else if sw & 0x6F == 0x27 {
            DriveState::OperationEnabled
        } else if sw & 0x6F == 0x07 {
            DriveState::QuickStopActive
        } else if sw & 0x4F == 0x0F {
            DriveState::FaultReactionActive
        } else if sw & 0x4F == 0x08 {
            DriveState::Fault
        } else {
            return None;
        })
    }

    /// Whether the drive follows setpoints.
    pub fn is_enabled(self) -> bool {
        self == DriveState::OperationEnabled
    }
}

/// The drive side of the state machine.
#[derive(Debug, Clone, Copy)]
pub struct Cia402 {
    state: DriveState,
    last_cw: u16,
}

impl Default for Cia402 {
    fn default() -> Self {
        Self::new()
    }
}

impl Cia402 {
    /// A drive after power-up: it initialises itself and reaches Switch on disabled.
    pub fn new() -> Self {
        Self {
            state: DriveState::SwitchOnDisabled,
            last_cw: 0,
        }
    }

    pub fn state(&self) -> DriveState {
        self.state
    }

    /// Applies one controlword (transitions 2..=12 and 15 of CiA 402).
    pub fn apply(&mut self, cw: u16) -> DriveState {
        use DriveState::*;
        let reset_edge = cw & 0x80 != 0 && self.last_cw & 0x80 == 0;
        self.last_cw = cw;
        let shutdown = cw & 0x87 == 0x06;
        let switch_on = cw & 0x8F == 0x07;
        let enable = cw & 0x8F == 0x0F;
        let disable_voltage = cw & 0x82 == 0x00;
        let quick_stop = cw & 0x86 == 0x02;
        self.state = match self.state {
            Fault if reset_edge => SwitchOnDisabled,
            Fault | FaultReactionActive | NotReadyToSwitchOn => self.state,
            SwitchOnDisabled if shutdown => ReadyToSwitchOn,
            ReadyToSwitchOn if switch_on => SwitchedOn,
            ReadyToSwitchOn if enable => SwitchedOn, // 3 then 4 on the next cycle
            ReadyToSwitchOn if disable_voltage || quick_stop => SwitchOnDisabled,
            SwitchedOn if enable => OperationEnabled,
            SwitchedOn if shutdown => ReadyToSwitchOn,
            SwitchedOn if disable_voltage || quick_stop => SwitchOnDisabled,
            OperationEnabled if switch_on => SwitchedOn,
            OperationEnabled if shutdown => ReadyToSwitchOn,
            OperationEnabled if disable_voltage => SwitchOnDisabled,
            OperationEnabled if quick_stop => QuickStopActive,
            QuickStopActive if disable_voltage => SwitchOnDisabled,
            s => s,
        };
        self.state
    }

    /// An internal fault: the drive runs its fault reaction (ramp to neutral), then
    /// [`Cia402::fault_reaction_done`] enters Fault.
    pub fn fault(&mut self) {
        if self.state != DriveState::Fault {
            self.state = DriveState::FaultReactionActive;
        }
    }

    /// The fault reaction finished (transition 14).
    pub fn fault_reaction_done(&mut self) {
        if self.state == DriveState::FaultReactionActive {
            self.state = DriveState::Fault;
        }
    }

    /// The quick stop ramp finished: the power stage turns off (transition 12).
    pub fn quick_stop_done(&mut self) {
        if self.state == DriveState::QuickStopActive {
            self.state = DriveState::SwitchOnDisabled;
        }
    }
}

/// The controller side: which controlword walks a drive from `state` toward Operation
/// enabled (or out of a fault).
pub fn controlword_toward_enabled(state: Option<DriveState>, last_cw: u16) -> u16 {
    use DriveState::*;
    match state {
        Some(Fault) => {
            // A rising edge of bit 7: alternate 0 and 0x80.
            if last_cw & 0x80 != 0 {
                0
            } else {
                controlword::FAULT_RESET
            }
        }
        Some(SwitchOnDisabled) | Some(NotReadyToSwitchOn) | None => controlword::SHUTDOWN,
        Some(ReadyToSwitchOn) => controlword::SWITCH_ON,
        Some(SwitchedOn) | Some(OperationEnabled) => controlword::ENABLE_OPERATION,
        Some(QuickStopActive) | Some(FaultReactionActive) => controlword::DISABLE_VOLTAGE,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use DriveState::*;

    #[test]
    fn statusword_round_trips() {
        for s in [
            NotReadyToSwitchOn,
            SwitchOnDisabled,
            ReadyToSwitchOn,
            SwitchedOn,
            OperationEnabled,
            QuickStopActive,
            FaultReactionActive,
            Fault,
        ] {
            // Bits outside the state mask (remote, target reached, warning) do not matter.
            assert_eq!(
                DriveState::from_statusword(s.statusword() | 0x0680),
                Some(s)
            );
        }
    }

    #[test]
    fn enable_sequence_and_fault_reset() {
        let mut d = Cia402::new();
        assert_eq!(d.state(), SwitchOnDisabled);
        // Enable operation straight from Switch on disabled is refused.
        assert_eq!(d.apply(0x0F), SwitchOnDisabled);
        assert_eq!(d.apply(0x06), ReadyToSwitchOn);
        assert_eq!(d.apply(0x07), SwitchedOn);
        assert_eq!(d.apply(0x0F), OperationEnabled);
        assert!(d.state().is_enabled());
        d.fault();
        assert_eq!(d.state(), FaultReactionActive);
        assert_eq!(
            d.apply(0x80),
            FaultReactionActive,
            "no reset during the reaction"
        );
        d.fault_reaction_done();
        assert_eq!(d.state(), Fault);
        // Bit 7 was already high: no rising edge yet.
        assert_eq!(d.apply(0x80), Fault);
        assert_eq!(d.apply(0x00), Fault);
        assert_eq!(d.apply(0x80), SwitchOnDisabled);
        // Quick stop from Operation enabled.
        for cw in [0x06, 0x07, 0x0F] {
            d.apply(cw);
        }
        assert_eq!(d.apply(0x02), QuickStopActive);
        d.quick_stop_done();
        assert_eq!(d.state(), SwitchOnDisabled);
    }

    #[test]
    fn controller_walks_drive_to_enabled() {
        let mut d = Cia402::new();
        d.fault();
        d.fault_reaction_done();
        let mut cw = 0;
        for _ in 0..8 {
            cw =
                controlword_toward_enabled(DriveState::from_statusword(d.state().statusword()), cw);
            d.apply(cw);
        }
        assert_eq!(d.state(), OperationEnabled);
    }
}
