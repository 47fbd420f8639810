//! Named bit flags of the basic sensor sub-payload.

/// Declares a `u8` newtype of bit flags with a named test per bit.
macro_rules! flag_byte {
    (
        $(#[$meta:meta])*
        $name:ident { $( $(#[$fmeta:meta])* $bit:ident = $value:expr, $test:ident; )* }
    ) => {
        $(#[$meta])*
        #[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
        pub struct $name(pub u8);

        impl $name {
            $( $(#[$fmeta])* pub const $bit: u8 = $value; )*
            $( $(#[$fmeta])* pub const fn $test(self) -> bool { self.0 & $value != 0 } )*

            /// Whether any bit is set (including bits this version does not name).
            pub const fn any(self) -> bool {
                self.0 != 0
            }

            /// The raw byte.
            pub const fn bits(self) -> u8 {
                self.0
            }
        }
    };
}

flag_byte! {
    /// Bumper contacts (basic sensor byte 2).
    Bumper {
        /// Right bumper.
        RIGHT = 0x01, right;
        /// Centre bumper.
        CENTRE = 0x02, centre;
        /// Left bumper.
        LEFT = 0x04, left;
    }
}

flag_byte! {
    /// Cliff sensors over the threshold (basic sensor byte 4).
    Cliff {
        /// Right cliff sensor.
        RIGHT = 0x01, right;
        /// Centre cliff sensor.
        CENTRE = 0x02, centre;
        /// Left cliff sensor.
        LEFT = 0x04, left;
    }
}

flag_byte! {
    /// Wheels dropped (basic sensor byte 3).
    WheelDrop {
        /// Right wheel dropped.
        RIGHT = 0x01, right;
        /// Left wheel dropped.
        LEFT = 0x02, left;
    }
}

flag_byte! {
    /// Motor overcurrent (basic sensor byte 14).
    Overcurrent {
        /// Left motor.
        LEFT = 0x01, left;
        /// Right motor.
        RIGHT = 0x02, right;
    }
}

flag_byte! {
    /// Touch buttons held (basic sensor byte 11). The base reports one at a time; edge-detect
    /// with [`Buttons::pressed_since`].
    Buttons {
        /// Button B0.
        B0 = 0x01, b0;
        /// Button B1.
        B1 = 0x02, b1;
        /// Button B2.
        B2 = 0x04, b2;
    }
}

impl Buttons {
    /// Buttons down now that were up in `previous`: the press edges.
    pub const fn pressed_since(self, previous: Buttons) -> Buttons {
        Buttons(self.0 & !previous.0)
    }
}

/// Charger state (basic sensor byte 12): low nibble the state, 0x10 the adapter.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct Charger(pub u8);

/// What the charger is doing.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ChargeState {
    /// Not charging (low nibble 0).
    Discharging,
    /// Charged, still connected (low nibble 2).
    Charged,
    /// Charging (low nibble 6).
    Charging,
    /// A low nibble the reference does not name.
    Unknown(u8),
}

impl Charger {
    /// Set when the power comes from the adapter; clear when from the dock.
    pub const ADAPTER: u8 = 0x10;

    /// The charging state from the low nibble; unknown values are kept, not guessed.
    pub const fn state(self) -> ChargeState {
        match self.0 & 0x0F {
            0 => ChargeState::Discharging,
            2 => ChargeState::Charged,
            6 => ChargeState::Charging,
            other => ChargeState::Unknown(other),
        }
    }

    /// Whether a charger is connected (charging or charged).
    pub const fn connected(self) -> bool {
        matches!(self.state(), ChargeState::Charged | ChargeState::Charging)
    }

    /// Whether the connected charger is the adapter (else the dock).
    pub const fn on_adapter(self) -> bool {
        self.0 & Self::ADAPTER != 0
    }

    /// The raw byte.
    pub const fn bits(self) -> u8 {
        self.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn named_bits() {
        let b = Bumper(Bumper::LEFT | Bumper::RIGHT);
        assert!(b.left() && b.right() && !b.centre() && b.any());
        assert!(!Bumper(0).any());
        assert!(WheelDrop(0x02).left() && !WheelDrop(0x02).right());
        assert!(Overcurrent(0x02).right());
        assert!(Cliff(0x02).centre());
    }

    #[test]
    fn button_edges() {
        assert_eq!(
            Buttons(Buttons::B1).pressed_since(Buttons(0)),
            Buttons(Buttons::B1)
        );
        assert_eq!(
            Buttons(Buttons::B1).pressed_since(Buttons(Buttons::B1)),
            Buttons(0)
        );
        assert!(Buttons(0x01).b0());
    }

    #[test]
    fn charger_states() {
        assert_eq!(Charger(0).state(), ChargeState::Discharging);
        assert_eq!(Charger(0x12).state(), ChargeState::Charged);
        assert!(Charger(0x16).on_adapter() && Charger(0x16).connected());
        assert!(!Charger(0x06).on_adapter());
        assert_eq!(Charger(0x0B).state(), ChargeState::Unknown(0x0B));
    }
}
