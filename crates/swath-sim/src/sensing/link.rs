//! The message link from a robot to its follower, carrying [`PredecessorMessage`]
//! `(v, ω, α)`: latency in whole control periods, random loss, and hold-last-value.

use std::collections::VecDeque;

use swath_core::follower::PredecessorMessage;

use crate::rng::Rng;

/// Largest latency a scenario may ask for, control periods.
pub const MAX_LATENCY: u32 = 1000;

/// Parameters of a link (`sensing.link.*`).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LinkParams {
    /// Delay in whole control periods: a message sent in period `n` arrives in period
    /// `n + latency` (0: the same period, today's behaviour); at most [`MAX_LATENCY`].
    pub latency: u32,
    /// Probability that a message is lost, in [0, 1].
    pub loss: f64,
}

/// A link with latency, loss and hold-last-value.
///
/// Each control period: [`Link::send`] the period's message (or skip it when there is none),
/// then call [`Link::receive`] **exactly once**, which closes the period. The follower gets
/// the newest message that has arrived by then, or, when nothing new arrived (lost, delayed,
/// not sent), the last one it got; `None` until the first arrives.
///
/// ```
/// use swath_core::follower::PredecessorMessage;
/// use swath_sim::rng::{Device, stream};
/// use swath_sim::sensing::link::{Link, LinkParams};
///
/// let mut rng = stream(0, 1, Device::LinkToFollower);
/// let mut link = Link::new(LinkParams { latency: 2, loss: 0.0 });
/// let msg = |v| PredecessorMessage { v, omega: 0.0, alpha: 0.0 };
/// let mut got = Vec::new();
/// for n in 0..5 {
///     link.send(msg(n as f64), &mut rng);
///     got.push(link.receive().map(|m| m.v));
/// }
/// assert_eq!(got, [None, None, Some(0.0), Some(1.0), Some(2.0)]);
/// ```
#[derive(Debug, Clone)]
pub struct Link {
    params: LinkParams,
    /// Messages in flight with the period they were sent in, oldest first.
    in_flight: VecDeque<(u64, PredecessorMessage)>,
    held: Option<PredecessorMessage>,
    /// The current period, counted by `receive`.
    period: u64,
    /// Period in which `held` was sent.
    held_sent: Option<u64>,
}

impl Link {
    /// A link with `params` (validated).
    pub fn new(params: LinkParams) -> Link {
        Link {
            params,
            in_flight: VecDeque::with_capacity(params.latency as usize + 1),
            held: None,
            period: 0,
            held_sent: None,
        }
    }

    /// Its parameters.
    pub fn params(&self) -> &LinkParams {
        &self.params
    }

    /// Puts this period's message on the link; it is lost with probability `loss`, drawn from
    /// `rng` (the sender's [`crate::rng::Device::LinkToFollower`] stream; one draw per
    /// message, none when `loss` is 0 or 1).
    #[inline]
    pub fn send(&mut self, message: PredecessorMessage, rng: &mut Rng) {
        if rng.chance(self.params.loss) {
            return;
        }
        if self.params.latency == 0 {
            // What `receive` would do with it: with no latency, every message it finds has
            // arrived, so it drains the queue, holding the newest one and its period (the queue
            // is empty between periods: nothing sent with latency 0 outlives a `receive`).
            self.held = Some(message);
            self.held_sent = Some(self.period);
            return;
        }
        self.in_flight.push_back((self.period, message));
    }

    /// What the follower has this period (see [`Link`]), and the start of the next period.
    #[inline]
    pub fn receive(&mut self) -> Option<PredecessorMessage> {
        let latency = u64::from(self.params.latency);
        // Without latency nothing is ever queued (`send` holds it at once).
        while latency > 0
            && let Some(&(sent, message)) = self.in_flight.front()
        {
            if sent + latency > self.period {
                break;
            }
            self.held = Some(message);
            self.held_sent = Some(sent);
            self.in_flight.pop_front();
        }
        self.period += 1;
        self.held
    }

    /// How many periods old the held message is, as of the last [`Link::receive`]: 0 for a
    /// message sent in that period. `None` before the first message arrived.
    #[inline]
    pub fn age(&self) -> Option<u64> {
        self.held_sent.map(|sent| self.period - 1 - sent)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::{Device, stream};

    /// The link as it was before latency 0 skipped the queue: every message through it, and
    /// `receive` draining it.
    struct Queued {
        link: Link,
    }

    impl Queued {
        fn period(
            &mut self,
            message: Option<PredecessorMessage>,
            rng: &mut Rng,
        ) -> Option<PredecessorMessage> {
            let link = &mut self.link;
            if let Some(m) = message
                && !rng.chance(link.params.loss)
            {
                link.in_flight.push_back((link.period, m));
            }
            let latency = u64::from(link.params.latency);
            while let Some(&(sent, message)) = link.in_flight.front() {
                if sent + latency > link.period {
                    break;
                }
                link.held = Some(message);
                link.held_sent = Some(sent);
                link.in_flight.pop_front();
            }
            link.period += 1;
            link.held
        }
    }

    /// Without latency, holding the message at once is the queue's behaviour: the same message,
    /// age and random draws, period after period, with messages skipped and lost (and with
    /// latency, the queue as it was).
    #[test]
    fn latency_zero_without_the_queue_is_the_queue() {
        for (latency, loss) in [0, 1, 3].into_iter().flat_map(|l| [(l, 0.0), (l, 0.3), (l, 1.0)]) {
            let params = LinkParams { latency, loss };
            let (mut fast, mut slow) = (Link::new(params), Queued { link: Link::new(params) });
            let (mut fast_rng, mut slow_rng) =
                (stream(5, 2, Device::LinkToFollower), stream(5, 2, Device::LinkToFollower));
            for n in 0..200u32 {
                let message =
                    (n % 7 != 3).then(|| PredecessorMessage { v: f64::from(n), omega: 0.5, alpha: -1.0 });
                if let Some(m) = message {
                    fast.send(m, &mut fast_rng);
                }
                let got = fast.receive();
                let want = slow.period(message, &mut slow_rng);
                assert_eq!(got, want, "loss {loss}, period {n}");
                assert_eq!(fast.age(), slow.link.age());
                assert!(latency > 0 || fast.in_flight.is_empty());
            }
            assert_eq!(fast_rng.uniform().to_bits(), slow_rng.uniform().to_bits());
        }
    }
}
