//! The keyboard model of `apprentice teleop`, pure: bytes from a raw terminal → keys →
//! velocity. The terminal handling lives in the command.

/// What a key press means.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Key {
    Faster,
    Slower,
    /// Turn counter-clockwise.
    Left,
    /// Turn clockwise.
    Right,
    Stop,
    Quit,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
enum State {
    #[default]
    Ground,
    /// After ESC.
    Escape,
    /// After ESC [ or ESC O, until the final byte.
    Sequence,
}

/// Decodes keys from a byte stream; an escape sequence split across reads is kept.
#[derive(Debug, Default)]
pub struct KeyDecoder {
    state: State,
}

impl KeyDecoder {
    pub fn new() -> Self {
        Self::default()
    }

    /// Feeds one byte; returns the key it completes, if any.
    pub fn feed(&mut self, b: u8) -> Option<Key> {
        match self.state {
            State::Ground => match b {
                0x1b => {
                    self.state = State::Escape;
                    None
                }
                b'w' | b'W' | b'k' => Some(Key::Faster),
                b's' | b'S' | b'j' => Some(Key::Slower),
                b'a' | b'A' | b'h' => Some(Key::Left),
                b'd' | b'D' | b'l' => Some(Key::Right),
                b' ' | b'x' | b'X' => Some(Key::Stop),
                // q, Ctrl-C, Ctrl-D (raw mode delivers them as bytes).
                b'q' | b'Q' | 0x03 | 0x04 => Some(Key::Quit),
                _ => None,
            },
            State::Escape => match b {
                b'[' | b'O' => {
                    self.state = State::Sequence;
                    None
                }
                _ => {
                    // A lone ESC followed by a key: drop the ESC, take the key.
                    self.state = State::Ground;
                    self.feed(b)
                }
            },
            State::Sequence => {
                if (0x40..=0x7e).contains(&b) {
                    self.state = State::Ground;
                    match b {
                        b'A' => Some(Key::Faster),
                        b'B' => Some(Key::Slower),
                        b'C' => Some(Key::Right),
                        b'D' => Some(Key::Left),
                        _ => None,
                    }
                } else {
                    // Parameter bytes (e.g. "1;5" of a modified arrow).
                    None
                }
            }
        }
    }
}

/// Velocity limits and steps of the keyboard.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TeleopLimits {
    /// m/s per key press.
    pub v_step: f32,
    /// rad/s per key press.
    pub omega_step: f32,
    pub v_max: f32,
    pub omega_max: f32,
}

impl Default for TeleopLimits {
    fn default() -> Self {
        Self {
            v_step: 0.05,
            omega_step: 0.2,
            v_max: 0.5,
            omega_max: 1.6,
        }
    }
}

/// The commanded velocity, in whole steps so that repeated presses do not drift.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TeleopState {
    limits: TeleopLimits,
    v_steps: i32,
    omega_steps: i32,
}

impl TeleopState {
    pub fn new(limits: TeleopLimits) -> Self {
        Self {
            limits,
            v_steps: 0,
            omega_steps: 0,
        }
    }

    /// Applies a key; returns false for `Quit`.
    pub fn apply(&mut self, key: Key) -> bool {
        let max_v = steps_within(self.limits.v_max, self.limits.v_step);
        let max_w = steps_within(self.limits.omega_max, self.limits.omega_step);
        match key {
            Key::Faster => self.v_steps = (self.v_steps + 1).min(max_v),
            Key::Slower => self.v_steps = (self.v_steps - 1).max(-max_v),
            Key::Left => self.omega_steps = (self.omega_steps + 1).min(max_w),
            Key::Right => self.omega_steps = (self.omega_steps - 1).max(-max_w),
            Key::Stop => {
                self.v_steps = 0;
                self.omega_steps = 0;
            }
            Key::Quit => {
                self.v_steps = 0;
                self.omega_steps = 0;
                return false;
            }
        }
        true
    }

    /// (v m/s, ω rad/s).
    pub fn velocity(&self) -> (f32, f32) {
        (
            self.v_steps as f32 * self.limits.v_step,
            self.omega_steps as f32 * self.limits.omega_step,
        )
    }
}

fn steps_within(max: f32, step: f32) -> i32 {
    if step > 0.0 && max.is_finite() && max > 0.0 {
        // Small epsilon: 0.5 / 0.05 is 9.999… in f32.
        ((max / step) + 1e-4).floor() as i32
    } else {
        0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn keys(bytes: &[u8]) -> Vec<Key> {
        let mut d = KeyDecoder::new();
        bytes.iter().filter_map(|&b| d.feed(b)).collect()
    }

    #[test]
    fn letters_arrows_and_modified_arrows_decode() {
        assert_eq!(
            keys(b"wsad q\x03"),
            [
                Key::Faster,
                Key::Slower,
                Key::Left,
                Key::Right,
                Key::Stop,
                Key::Quit,
                Key::Quit
            ]
        );
        assert_eq!(
            keys(b"\x1b[A\x1b[B\x1b[C\x1b[D\x1bOA\x1b[1;5C"),
            [
                Key::Faster,
                Key::Slower,
                Key::Right,
                Key::Left,
                Key::Faster,
                Key::Right
            ]
        );
        // Unknown sequences and bytes are ignored; a lone ESC does not eat the next key.
        assert_eq!(keys(b"\x1b[5~z\x1bw"), [Key::Faster]);
    }

    #[test]
    fn a_sequence_split_across_reads_still_decodes() {
        let mut d = KeyDecoder::new();
        assert_eq!(d.feed(0x1b), None);
        assert_eq!(d.feed(b'['), None);
        assert_eq!(d.feed(b'D'), Some(Key::Left));
    }

    #[test]
    fn velocity_steps_clamp_and_stop() {
        let mut s = TeleopState::new(TeleopLimits::default());
        for _ in 0..30 {
            s.apply(Key::Faster);
        }
        assert_eq!(s.velocity().0, 0.5);
        for _ in 0..3 {
            s.apply(Key::Slower);
        }
        assert!((s.velocity().0 - 0.35).abs() < 1e-6);
        for _ in 0..20 {
            s.apply(Key::Right);
        }
        assert!((s.velocity().1 + 1.6).abs() < 1e-6);
        assert!(s.apply(Key::Stop));
        assert_eq!(s.velocity(), (0.0, 0.0));
        s.apply(Key::Left);
        assert!(!s.apply(Key::Quit));
        assert_eq!(s.velocity(), (0.0, 0.0));
    }
}
