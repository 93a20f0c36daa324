//! What the cars say about themselves: their heartbeats (`H` frames), kept per car.

use std::time::{Duration, Instant};

use crate::link::protocol::{CarIdentity, Heartbeat};

/// One car as the host last heard it, for the console.
#[derive(Debug, Clone, PartialEq)]
pub struct CarStatus {
    pub robot: u8,
    /// Host seq of the last motion frame (`M` for this car, or `S`) the car carried out;
    /// `None` before its first heartbeat.
    pub applied_seq: Option<u16>,
    /// Seq of the host's latest `M` frame for this car: `applied_seq` trails it by the
    /// radio's latency, and stays behind when the car misses commands.
    pub commanded_seq: Option<u16>,
    /// `None` when the car cannot measure it (the Tiny:bit cannot: the heartbeat says 0).
    pub battery_mv: Option<u16>,
    /// Since the last heartbeat arrived; `None`: never heard (a car off, on another band,
    /// or without its id).
    pub age: Option<Duration>,
    pub heartbeats: u64,
    /// Serial number, firmware version and marker colours' CRC of its last heartbeat
    /// (firmware 2 on).
    pub identity: Option<CarIdentity>,
    /// Other serial numbers that claimed this id in the last [`DUPLICATE_WINDOW`]: a
    /// second car given the same id.
    pub also_claimed_by: Vec<u32>,
}

/// Two serial numbers heard for one id within this long are a duplicated id.
pub const DUPLICATE_WINDOW: Duration = Duration::from_secs(2);

impl CarStatus {
    /// What the status bar shows of it.
    pub fn health(&self) -> crate::robot::CarHealth {
        crate::robot::CarHealth {
            robot: self.robot,
            heard_s_ago: self.age.map(|a| a.as_secs_f64()),
            // Seqs count every host frame; a car a few frames behind is the radio's
            // latency, one far behind is missing commands. A stop-all applied after the
            // last command is ahead of it: no lag.
            lag: match (self.commanded_seq, self.applied_seq) {
                (Some(c), Some(a)) => Some(c.wrapping_sub(a)).filter(|d| *d < u16::MAX / 2),
                _ => None,
            }
            .or(self.applied_seq.map(|_| 0)),
            battery_mv: self.battery_mv,
        }
    }
}

#[derive(Debug, Clone)]
struct Heard {
    beat: Heartbeat,
    at: Instant,
    /// Lockstep world time of the backend when it came, s.
    at_world_s: f64,
    count: u64,
    /// Every serial heard for this id, with when it was last heard.
    serials: Vec<(u32, Instant)>,
}

/// Heartbeats and the seq of the latest motor frame, per robot id.
#[derive(Debug, Default)]
pub(super) struct CarBoard {
    heard: Vec<Option<Heard>>,
    commanded: Vec<Option<u16>>,
}

fn slot<T: Default + Clone>(v: &mut Vec<T>, k: usize) -> &mut T {
    if v.len() <= k {
        v.resize(k + 1, T::default());
    }
    &mut v[k]
}

impl CarBoard {
    pub(super) fn heartbeat(&mut self, beat: Heartbeat, now: Instant, world_s: f64) {
        let s = slot(&mut self.heard, beat.robot as usize);
        let count = s.as_ref().map_or(0, |h| h.count) + 1;
        let mut serials = s.take().map(|h| h.serials).unwrap_or_default();
        if let Some(id) = beat.car {
            serials.retain(|(x, at)| *x != id.serial && now.duration_since(*at) < DUPLICATE_WINDOW);
            serials.push((id.serial, now));
        }
        *s = Some(Heard {
            beat,
            at: now,
            at_world_s: world_s,
            count,
            serials,
        });
    }

    /// Robot `k`'s last heartbeat: when (real, world time s), if ever.
    pub(super) fn last_heard(&self, k: usize) -> Option<(Instant, f64)> {
        self.heard
            .get(k)
            .and_then(Option::as_ref)
            .map(|h| (h.at, h.at_world_s))
    }

    pub(super) fn commanded(&mut self, robot: u8, seq: u16) {
        *slot(&mut self.commanded, robot as usize) = Some(seq);
    }

    /// Every car heard from or commanded, by id.
    pub(super) fn status(&self, now: Instant) -> Vec<CarStatus> {
        let n = self.heard.len().max(self.commanded.len());
        (0..n)
            .filter_map(|k| {
                let heard = self.heard.get(k).cloned().flatten();
                let commanded_seq = self.commanded.get(k).copied().flatten();
                if heard.is_none() && commanded_seq.is_none() {
                    return None;
                }
                let h = heard.as_ref();
                let identity = h.and_then(|h| h.beat.car);
                Some(CarStatus {
                    robot: k as u8,
                    applied_seq: h.map(|h| h.beat.seq),
                    commanded_seq,
                    battery_mv: h
                        .and_then(|h| (h.beat.battery_mv > 0).then_some(h.beat.battery_mv)),
                    age: h.map(|h| now.saturating_duration_since(h.at)),
                    heartbeats: h.map_or(0, |h| h.count),
                    identity,
                    also_claimed_by: h.map_or(Vec::new(), |h| {
                        h.serials
                            .iter()
                            .filter(|(x, at)| {
                                Some(*x) != identity.map(|i| i.serial)
                                    && now.saturating_duration_since(*at) < DUPLICATE_WINDOW
                            })
                            .map(|(x, _)| *x)
                            .collect()
                    }),
                })
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keeps_the_latest_heartbeat_per_car_and_lists_silent_commanded_cars() {
        let t0 = Instant::now();
        let mut b = CarBoard::default();
        b.commanded(2, 40);
        b.heartbeat(
            Heartbeat {
                robot: 0,
                seq: 7,
                battery_mv: 0,
                car: None,
            },
            t0,
            0.0,
        );
        b.heartbeat(
            Heartbeat {
                robot: 0,
                seq: 9,
                battery_mv: 3700,
                car: None,
            },
            t0 + Duration::from_millis(200),
            0.2,
        );
        let s = b.status(t0 + Duration::from_millis(250));
        assert_eq!(s.len(), 2);
        assert_eq!(s[0].robot, 0);
        assert_eq!(s[0].applied_seq, Some(9));
        assert_eq!(s[0].battery_mv, Some(3700));
        assert_eq!(s[0].heartbeats, 2);
        assert_eq!(s[0].age, Some(Duration::from_millis(50)));
        assert_eq!(s[1].robot, 2);
        assert_eq!(s[1].age, None, "commanded but never heard");
        assert_eq!(s[1].commanded_seq, Some(40));
    }
}
