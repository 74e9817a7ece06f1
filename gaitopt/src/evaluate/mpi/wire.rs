//! The messages between rank 0 and the worker ranks, as bytes: a kind byte, then little-endian numbers.
//! Chromosomes and metrics travel as plain `f64`s (bit for bit), never as files or text.

use plant::metrics::GaitMetrics;
use thiserror::Error;

use crate::evaluate::metrics_codec;

/// A message of the protocol.
#[derive(Debug, Clone, PartialEq)]
pub enum Msg {
    /// Rank 0 -> worker: the evaluation settings ([`crate::evaluate::EvalSetup`] as JSON), once.
    Setup(Vec<u8>),
    /// Rank 0 -> worker: evaluate chromosome `x`; answer with [`Msg::Done`] and the same `id`.
    Task {
        /// Rank 0's number of the task.
        id: u64,
        /// The chromosome.
        x: Vec<f64>,
    },
    /// Rank 0 -> worker: the session is over; finish.
    Stop,
    /// Worker -> rank 0: set up, with `slots` evaluation threads.
    Ready {
        /// Evaluations the rank runs at once.
        slots: u32,
        /// Its process id (to tell a dead process on rank 0's node).
        pid: u32,
        /// Its node.
        host: String,
    },
    /// Worker -> rank 0: the result of task `id`, and how long the evaluation took on the worker.
    Done {
        /// The task.
        id: u64,
        /// Seconds the evaluation took.
        seconds: f64,
        /// The chromosome's metrics, or the evaluation's error message.
        outcome: Result<GaitMetrics, String>,
    },
    /// Worker -> rank 0: still alive (sent when it has sent nothing else for a while).
    Alive,
    /// Worker -> rank 0: it could not set up its evaluator.
    Failed(String),
}

/// A message that cannot be decoded (a bug or a foreign sender).
#[derive(Debug, Error, PartialEq)]
#[error("malformed MPI message ({0}): are all ranks the same optimizer binary?")]
pub struct WireError(&'static str);

const SETUP: u8 = 1;
const TASK: u8 = 2;
const STOP: u8 = 3;
const READY: u8 = 10;
const DONE_OK: u8 = 11;
const DONE_ERR: u8 = 12;
const ALIVE: u8 = 13;
const FAILED: u8 = 14;

fn u64_at(b: &[u8], at: usize) -> Result<u64, WireError> {
    b.get(at..at + 8)
        .map(|s| u64::from_le_bytes(s.try_into().expect("8 bytes")))
        .ok_or(WireError("too short"))
}

fn u32_at(b: &[u8], at: usize) -> Result<u32, WireError> {
    b.get(at..at + 4)
        .map(|s| u32::from_le_bytes(s.try_into().expect("4 bytes")))
        .ok_or(WireError("too short"))
}

fn text(b: &[u8]) -> Result<String, WireError> {
    String::from_utf8(b.to_vec()).map_err(|_| WireError("text is not UTF-8"))
}

/// The metrics of a result's bytes: [`metrics_codec::COUNT`] little-endian `f64`s.
fn metrics(b: &[u8]) -> Result<GaitMetrics, WireError> {
    if b.len() != 8 * metrics_codec::COUNT {
        return Err(WireError("a result is not the metrics' numbers"));
    }
    let nums: Vec<f64> = b
        .chunks_exact(8)
        .map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes")))
        .collect();
    metrics_codec::from_numbers(&nums).ok_or(WireError("a fall kind is not 0 to 3"))
}

impl Msg {
    /// The bytes of the message.
    pub fn encode(&self) -> Vec<u8> {
        let mut b = Vec::with_capacity(64);
        match self {
            Msg::Setup(json) => {
                b.push(SETUP);
                b.extend_from_slice(json);
            }
            Msg::Task { id, x } => {
                b.push(TASK);
                b.extend_from_slice(&id.to_le_bytes());
                for v in x {
                    b.extend_from_slice(&v.to_le_bytes());
                }
            }
            Msg::Stop => b.push(STOP),
            Msg::Ready { slots, pid, host } => {
                b.push(READY);
                b.extend_from_slice(&slots.to_le_bytes());
                b.extend_from_slice(&pid.to_le_bytes());
                b.extend_from_slice(host.as_bytes());
            }
            Msg::Done {
                id,
                seconds,
                outcome,
            } => {
                b.push(if outcome.is_ok() { DONE_OK } else { DONE_ERR });
                b.extend_from_slice(&id.to_le_bytes());
                b.extend_from_slice(&seconds.to_le_bytes());
                match outcome {
                    Ok(m) => {
                        for v in metrics_codec::to_numbers(m) {
                            b.extend_from_slice(&v.to_le_bytes());
                        }
                    }
                    Err(m) => b.extend_from_slice(m.as_bytes()),
                }
            }
            Msg::Alive => b.push(ALIVE),
            Msg::Failed(m) => {
                b.push(FAILED);
                b.extend_from_slice(m.as_bytes());
            }
        }
        b
    }

    /// The message of `b`.
    pub fn decode(b: &[u8]) -> Result<Msg, WireError> {
        let (&kind, rest) = b.split_first().ok_or(WireError("empty"))?;
        Ok(match kind {
            SETUP => Msg::Setup(rest.to_vec()),
            TASK => {
                let id = u64_at(rest, 0)?;
                let genes = &rest[8..];
                if genes.len() % 8 != 0 {
                    return Err(WireError("a chromosome is not a whole number of f64s"));
                }
                let x = genes
                    .chunks_exact(8)
                    .map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes")))
                    .collect();
                Msg::Task { id, x }
            }
            STOP if rest.is_empty() => Msg::Stop,
            READY => Msg::Ready {
                slots: u32_at(rest, 0)?,
                pid: u32_at(rest, 4)?,
                host: text(&rest[8..])?,
            },
            DONE_OK | DONE_ERR => {
                let id = u64_at(rest, 0)?;
                let seconds = f64::from_bits(u64_at(rest, 8)?);
                let outcome = if kind == DONE_OK {
                    Ok(metrics(&rest[16..])?)
                } else {
                    Err(text(&rest[16..])?)
                };
                Msg::Done {
                    id,
                    seconds,
                    outcome,
                }
            }
            ALIVE if rest.is_empty() => Msg::Alive,
            FAILED => Msg::Failed(text(rest)?),
            _ => return Err(WireError("unknown kind")),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use plant::metrics::{Fall, FallReason};

    /// Metrics with every kind of number (no NaN, so that `==` compares them).
    fn metrics(fall: Option<Fall>) -> GaitMetrics {
        GaitMetrics {
            duration: 11.97,
            velocity: 0.1 + 0.2,
            vibration: f64::MIN_POSITIVE,
            wsm_mean: -3.5,
            wsm_min: 1e-300,
            static_margin_mean: f64::INFINITY,
            static_margin_min: -0.0,
            duty_factor: [0.1, 0.2, 0.3, 0.75],
            samples: 400,
            fall,
        }
    }

    #[test]
    fn every_message_round_trips_bit_for_bit() {
        let msgs = [
            Msg::Setup(br#"{"fmu":"a.fmu"}"#.to_vec()),
            Msg::Task {
                id: u64::MAX - 3,
                x: vec![0.1, -0.0, f64::MIN_POSITIVE, 3600.0, 1e-300, -40.0, 127.0],
            },
            Msg::Task { id: 0, x: vec![] },
            Msg::Stop,
            Msg::Ready {
                slots: 4,
                pid: 123_456,
                host: "node-ü7".into(),
            },
            Msg::Done {
                id: 9,
                seconds: 0.0431,
                outcome: Ok(metrics(None)),
            },
            Msg::Done {
                id: 11,
                seconds: 0.01,
                outcome: Ok(metrics(Some(Fall {
                    reason: FallReason::Roll(-0.75),
                    time: 3.217,
                }))),
            },
            Msg::Done {
                id: 12,
                seconds: 0.01,
                outcome: Ok(metrics(Some(Fall {
                    reason: FallReason::TrunkTooLow(0.0612),
                    time: 10.02,
                }))),
            },
            Msg::Done {
                id: 10,
                seconds: 1.5,
                outcome: Err("the FMU failed: doStep".into()),
            },
            Msg::Alive,
            Msg::Failed("opening x.fmu: no such file".into()),
        ];
        for m in msgs {
            let back = Msg::decode(&m.encode()).unwrap();
            assert_eq!(back, m);
            if let (Msg::Task { x: a, .. }, Msg::Task { x: b, .. }) = (&m, &back) {
                let bits = |v: &[f64]| v.iter().map(|f| f.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(a), bits(b), "-0.0 and every bit kept");
            }
            if let (Msg::Done { outcome: Ok(a), .. }, Msg::Done { outcome: Ok(b), .. }) =
                (&m, &back)
            {
                let bits = |m| metrics_codec::to_numbers(m).map(f64::to_bits);
                assert_eq!(bits(a), bits(b), "-0.0 and every bit kept");
            }
        }
        // NaN metrics keep their bits too (an SSP plant without contact outputs gives NaN duty factors).
        let nan = f64::from_bits(0x7ff8_0000_0000_0123);
        let mut m = metrics(None);
        m.velocity = nan;
        m.duty_factor = [f64::NAN; 4];
        let Msg::Done {
            outcome: Ok(back), ..
        } = Msg::decode(
            &Msg::Done {
                id: 1,
                seconds: 0.0,
                outcome: Ok(m),
            }
            .encode(),
        )
        .unwrap()
        else {
            panic!("not a result");
        };
        assert_eq!(back.velocity.to_bits(), nan.to_bits());
        assert!(back.duty_factor.iter().all(|d| d.is_nan()));
    }

    #[test]
    fn malformed_messages_are_errors_not_panics() {
        let fall_kind = |kind: f64| {
            let mut nums = metrics_codec::to_numbers(&metrics(None));
            nums[12] = kind;
            let mut b = vec![DONE_OK];
            b.extend_from_slice(&[0; 16]);
            for v in nums {
                b.extend_from_slice(&v.to_le_bytes());
            }
            b
        };
        assert!(Msg::decode(&fall_kind(3.0)).is_ok(), "a pitch fall decodes");
        for bad in [
            &[][..],
            &[TASK, 1, 2][..],
            &[TASK, 0, 0, 0, 0, 0, 0, 0, 0, 1][..],
            &[DONE_OK, 0, 0, 0, 0, 0, 0, 0, 0][..],
            &[[DONE_OK].as_slice(), &[0; 16], &[0; 8]].concat()[..],
            &[
                [DONE_OK].as_slice(),
                &[0; 16],
                &[0; 8 * metrics_codec::COUNT - 1],
            ]
            .concat()[..],
            &fall_kind(4.0)[..],
            &fall_kind(f64::NAN)[..],
            &[STOP, 0][..],
            &[READY, 1, 0, 0, 0][..],
            &[FAILED, 0xff, 0xfe][..],
            &[99][..],
        ] {
            assert!(Msg::decode(bad).is_err(), "{bad:?} decoded");
        }
    }
}
