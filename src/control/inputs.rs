//! Edge detection for the Kobuki's operator inputs: the three buttons and an optional mode switch
//! wired to one of its digital inputs. Pure; the switch debounce takes time as an input.

use std::time::Duration;

/// A Kobuki button (basic sensor byte 11: 0x01 B0, 0x02 B1, 0x04 B2).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Button {
    /// Toggles teaching; resets a halt after B2 acknowledged it.
    B0,
    /// Starts (and stops) driving.
    B1,
    /// Halts.
    B2,
}

impl Button {
    pub const ALL: [Button; 3] = [Button::B0, Button::B1, Button::B2];

    pub const fn mask(self) -> u8 {
        match self {
            Button::B0 => 0x01,
            Button::B1 => 0x02,
            Button::B2 => 0x04,
        }
    }

    pub const fn name(self) -> &'static str {
        match self {
            Button::B0 => "B0",
            Button::B1 => "B1",
            Button::B2 => "B2",
        }
    }
}

/// Press edges of the buttons in one update, in B0, B1, B2 order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Presses(u8);

impl Presses {
    pub fn is_empty(self) -> bool {
        self.0 == 0
    }

    pub fn contains(self, b: Button) -> bool {
        self.0 & b.mask() != 0
    }
}

impl Iterator for Presses {
    type Item = Button;

    fn next(&mut self) -> Option<Button> {
        let b = Button::ALL.into_iter().find(|b| self.0 & b.mask() != 0)?;
        self.0 &= !b.mask();
        Some(b)
    }
}

/// Turns the raw button byte of successive feedback frames into press edges.
///
/// The first byte seen only sets the baseline: a button held while the daemon starts (or while
/// the base reconnects, see [`ButtonEdges::rebaseline`]) is not a press.
#[derive(Debug, Clone, Copy, Default)]
pub struct ButtonEdges {
    last: Option<u8>,
}

impl ButtonEdges {
    pub const fn new() -> Self {
        Self { last: None }
    }

    /// Feeds the button byte of one frame; returns the buttons that went from up to down.
    /// Bits other than B0..B2 are ignored.
    pub fn update(&mut self, raw: u8) -> Presses {
        let now = raw & 0x07;
        let pressed = match self.last {
            Some(last) => now & !last,
            None => 0,
        };
        self.last = Some(now);
        Presses(pressed)
    }

    /// Forget the last byte (call after a reconnect): the next frame is a new baseline.
    pub fn rebaseline(&mut self) {
        self.last = None;
    }
}

/// A two-position switch on one Kobuki digital input (GP input bits 0–3), debounced.
///
/// Reports a change only after the new level has been stable for `debounce`. The first sample
/// sets the baseline without a report, so a switch left on across a restart does not start a
/// teaching session by itself.
#[derive(Debug, Clone, Copy)]
pub struct ModeSwitch {
    mask: u16,
    active_high: bool,
    debounce: Duration,
    stable: Option<bool>,
    candidate: Option<(bool, Duration)>,
}

impl ModeSwitch {
    /// `bit` is the digital input number 0–3 (higher values are masked to 0–15 and never set by
    /// the Kobuki). `active_high`: the switch is "on" when the input reads 1.
    pub fn new(bit: u8, active_high: bool, debounce: Duration) -> Self {
        Self {
            mask: 1u16 << (bit & 0x0F),
            active_high,
            debounce,
            stable: None,
            candidate: None,
        }
    }

    /// The debounced level, once known.
    pub fn is_on(&self) -> Option<bool> {
        self.stable
    }

    /// Feeds the digital-input word of one GP-input frame. Returns `Some(on)` when the debounced
    /// level changes.
    pub fn update(&mut self, digital_inputs: u16, now: Duration) -> Option<bool> {
        let level = (digital_inputs & self.mask != 0) == self.active_high;
        let Some(stable) = self.stable else {
            self.stable = Some(level);
            return None;
        };
        if level == stable {
            self.candidate = None;
            return None;
        }
        let since = match self.candidate {
            Some((l, t)) if l == level => t,
            _ => {
                self.candidate = Some((level, now));
                now
            }
        };
        if now.saturating_sub(since) >= self.debounce {
            self.stable = Some(level);
            self.candidate = None;
            Some(level)
        } else {
            None
        }
    }

    /// Forget the level (call after a reconnect).
    pub fn rebaseline(&mut self) {
        self.stable = None;
        self.candidate = None;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ms(v: u64) -> Duration {
        Duration::from_millis(v)
    }

    #[test]
    fn first_byte_is_a_baseline() {
        let mut e = ButtonEdges::new();
        assert!(e.update(0x01).is_empty(), "held at start is not a press");
        assert!(e.update(0x01).is_empty());
        assert!(e.update(0x00).is_empty(), "release is not a press");
        assert_eq!(e.update(0x01).collect::<Vec<_>>(), vec![Button::B0]);
    }

    #[test]
    fn several_presses_in_one_frame_come_in_order() {
        let mut e = ButtonEdges::new();
        e.update(0);
        let p = e.update(0x07 | 0xF0);
        assert!(p.contains(Button::B2));
        assert_eq!(
            p.collect::<Vec<_>>(),
            vec![Button::B0, Button::B1, Button::B2]
        );
        assert_eq!(e.update(0x03).count(), 0, "still held");
        assert_eq!(e.update(0x07).collect::<Vec<_>>(), vec![Button::B2]);
    }

    #[test]
    fn rebaseline_swallows_a_held_button() {
        let mut e = ButtonEdges::new();
        e.update(0);
        e.rebaseline();
        assert!(e.update(0x02).is_empty());
    }

    #[test]
    fn switch_debounces_and_baselines() {
        let mut s = ModeSwitch::new(2, true, ms(60));
        assert_eq!(s.update(0b0100, ms(0)), None, "baseline");
        assert_eq!(s.is_on(), Some(true));
        assert_eq!(s.update(0, ms(20)), None);
        assert_eq!(s.update(0b0100, ms(40)), None, "bounce back resets");
        assert_eq!(s.update(0, ms(60)), None);
        assert_eq!(s.update(0, ms(100)), None);
        assert_eq!(s.update(0, ms(120)), Some(false));
        assert_eq!(s.update(0, ms(140)), None, "reported once");
        assert_eq!(s.update(0b1011, ms(160)), None, "other bits ignored");
    }

    #[test]
    fn switch_active_low() {
        let mut s = ModeSwitch::new(0, false, Duration::ZERO);
        assert_eq!(s.update(1, ms(0)), None);
        assert_eq!(s.is_on(), Some(false));
        assert_eq!(s.update(0, ms(20)), Some(true));
    }
}
