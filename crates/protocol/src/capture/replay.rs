//! Feeds a capture through exactly the decoders the daemon runs.

use super::format::{Device, Record, RecordKind};
use crate::kobuki::{self, Command, CommandDecoder, Feedback, FeedbackDecoder};
use crate::stargazer::{self, Reply, ReplyDecoder, Request, RequestDecoder};

/// One decoded item of a replayed record.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Decoded {
    /// Kobuki feedback (rx).
    Feedback(Feedback),
    /// Kobuki command (tx).
    Command(Command),
    /// StarGazer sentence from the sensor (rx).
    Reply(Reply),
    /// StarGazer sentence from the host (tx).
    Request(Request),
    /// The port was (re)opened; that device's decoders were restarted.
    Opened,
    /// The port was closed or lost; that device's decoders were restarted.
    Closed,
}

/// The four decoders, one per device and direction. Records of unknown devices or kinds are
/// skipped.
#[derive(Clone, Debug, Default)]
pub struct Replayer {
    /// Kobuki rx: the daemon's decoder.
    pub kobuki_rx: FeedbackDecoder,
    /// Kobuki tx.
    pub kobuki_tx: CommandDecoder,
    /// StarGazer rx: the daemon's decoder.
    pub stargazer_rx: ReplyDecoder,
    /// StarGazer tx.
    pub stargazer_tx: RequestDecoder,
}

impl Replayer {
    /// Fresh decoders.
    pub fn new() -> Self {
        Self::default()
    }

    /// The items `record` completes, in order. Drain the iterator.
    pub fn replay<'a>(&'a mut self, record: Record<'a>) -> Replay<'a> {
        let pending_event = match record.kind {
            RecordKind::Opened | RecordKind::Closed => {
                match record.device {
                    Device::Kobuki => {
                        self.kobuki_rx.reset();
                        self.kobuki_tx.reset();
                    }
                    Device::StarGazer => {
                        self.stargazer_rx.reset();
                        self.stargazer_tx.reset();
                    }
                    Device::Other(_) => {}
                }
                match (record.device, record.kind) {
                    (Device::Other(_), _) => None,
                    (_, RecordKind::Opened) => Some(Decoded::Opened),
                    _ => Some(Decoded::Closed),
                }
            }
            _ => None,
        };
        Replay {
            replayer: self,
            record,
            pending_event,
        }
    }

    /// At the end of the capture: the frames still held inside incomplete candidates (see
    /// [`FeedbackDecoder::finish`]), as `(device, direction, item)`; afterwards nothing is
    /// pending. Drain it.
    pub fn finish(&mut self) -> Finish<'_> {
        Finish {
            replayer: self,
            stage: 0,
        }
    }

    /// Counters of the Kobuki decoders `(rx, tx)`.
    pub fn kobuki_stats(&self) -> (kobuki::Stats, kobuki::Stats) {
        (self.kobuki_rx.stats(), self.kobuki_tx.stats())
    }

    /// Counters of the StarGazer decoders `(rx, tx)`.
    pub fn stargazer_stats(&self) -> (stargazer::Stats, stargazer::Stats) {
        (self.stargazer_rx.stats(), self.stargazer_tx.stats())
    }
}

/// Iterator over the items of one replayed record; see [`Replayer::replay`].
#[must_use = "records are decoded only while the iterator is driven"]
pub struct Replay<'a> {
    replayer: &'a mut Replayer,
    record: Record<'a>,
    pending_event: Option<Decoded>,
}

impl Replay<'_> {
    /// The record being replayed.
    pub fn record(&self) -> &Record<'_> {
        &self.record
    }
}

impl Iterator for Replay<'_> {
    type Item = Decoded;

    fn next(&mut self) -> Option<Decoded> {
        if let Some(e) = self.pending_event.take() {
            return Some(e);
        }
        let r = &mut *self.replayer;
        let data = &mut self.record.data;
        match (self.record.device, self.record.kind) {
            (Device::Kobuki, RecordKind::Rx) => r.kobuki_rx.poll(data).map(Decoded::Feedback),
            (Device::Kobuki, RecordKind::Tx) => r.kobuki_tx.poll(data).map(Decoded::Command),
            (Device::StarGazer, RecordKind::Rx) => r.stargazer_rx.poll(data).map(Decoded::Reply),
            (Device::StarGazer, RecordKind::Tx) => r.stargazer_tx.poll(data).map(Decoded::Request),
            _ => None,
        }
    }
}

/// Iterator over what the decoders still held at the end; see [`Replayer::finish`].
#[must_use = "pending frames are decoded only while the iterator is driven"]
pub struct Finish<'a> {
    replayer: &'a mut Replayer,
    stage: u8,
}

impl Iterator for Finish<'_> {
    type Item = (Device, RecordKind, Decoded);

    fn next(&mut self) -> Option<Self::Item> {
        let r = &mut *self.replayer;
        loop {
            let item = match self.stage {
                0 => r
                    .kobuki_rx
                    .finish()
                    .map(|f| (Device::Kobuki, RecordKind::Rx, Decoded::Feedback(f))),
                1 => r
                    .kobuki_tx
                    .finish()
                    .map(|c| (Device::Kobuki, RecordKind::Tx, Decoded::Command(c))),
                2 => r
                    .stargazer_rx
                    .finish()
                    .map(|x| (Device::StarGazer, RecordKind::Rx, Decoded::Reply(x))),
                3 => r
                    .stargazer_tx
                    .finish()
                    .map(|x| (Device::StarGazer, RecordKind::Tx, Decoded::Request(x))),
                _ => return None,
            };
            match item {
                Some(i) => return Some(i),
                None => self.stage += 1,
            }
        }
    }
}
