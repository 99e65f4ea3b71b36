//! The e-stop latch that every actuator-commanding node holds (`mock_hardware`, `arm_impedance`,
//! `base_controller`, `cep_controller`). Each node latches on its own, so an e-stop reaches it
//! directly (one DDS hop, no relay) and holds even if another node has died.
//!
//! Inputs (relative names, resolved in the node's namespace like every topic of the stack):
//! - `e_stop` (std_msgs/Bool): `true` engages the latch. `false` does not clear it (it is
//!   ignored with a warning): a released button is not a reset.
//! - `e_stop/reset` (std_msgs/Empty): the explicit reset; clears the latch.
//! - `~/e_stop` (std_srvs/SetBool): `true` engages, `false` resets this node's latch; the response
//!   says what the latch is now.
//!
//! What "engaged" does is the node's: mock_hardware holds the arm (MODE_HOLD) and brakes the base
//! whatever it is commanded; arm_impedance answers every arm state with MODE_HOLD; base_controller
//! sends zero twists and ends or refuses `~/move_to` goals; cep_controller ends the running goal
//! with STOP_FAULT and refuses new ones. A node started while an e-stop is engaged elsewhere does
//! not know of it (volatile topics): the hardware's own latch (mock_hardware's) still holds.

use std::sync::Arc;

use epc_msgs::std_msgs::msg::{Bool, Empty};
use epc_msgs::std_srvs::srv::{SetBool, SetBoolResponse};
use futures::StreamExt;
use tokio::sync::watch;

use crate::log::Logger;
use crate::node::EpcNode;
use crate::params::NodeParams;
use crate::qos;

/// The latch: `Some(why)` while engaged.
#[derive(Clone)]
pub struct EStop {
    state: Arc<watch::Sender<Option<String>>>,
    logger: Logger,
}

impl EStop {
    /// A latch with no inputs (for tests and in-process use).
    pub fn new(logger: Logger) -> Self {
        Self { state: Arc::new(watch::channel(None).0), logger }
    }

    /// The latch with its inputs on `node`: the `e_stop` and `e_stop/reset` subscriptions and
    /// the `~/e_stop` service.
    pub fn spawn<P: NodeParams>(node: &mut EpcNode<P>) -> anyhow::Result<Self> {
        let latch = Self::new(node.logger());
        let engage = node.subscription::<Bool>("e_stop", qos::reliable())?;
        let topic = node.resolve("e_stop")?.to_string();
        let reset = node.subscription::<Empty>("e_stop/reset", qos::reliable())?;
        let reset_topic = node.resolve("e_stop/reset")?.to_string();
        let server = node.service_server::<SetBool>("~/e_stop")?;
        let service = node.resolve("~/e_stop")?.to_string();
        let (l, hint) = (latch.clone(), format!("until {reset_topic} or {service} false"));
        tokio::spawn(async move {
            let mut stream = Box::pin(engage.async_stream());
            while let Some(sample) = stream.next().await {
                match sample {
                    Ok((m, _)) if m.data => l.engage(&format!("{topic} true")),
                    Ok(_) if l.engaged().is_some() => {
                        l.logger.warn(&format!("{topic} false ignored: the e-stop stays engaged {hint}"))
                    }
                    Ok(_) => {}
                    Err(e) => l.logger.warn_throttled("e_stop_rx", &format!("{topic}: cannot read sample: {e:?}")),
                }
            }
        });
        let l = latch.clone();
        tokio::spawn(async move {
            let mut stream = Box::pin(reset.async_stream());
            while let Some(sample) = stream.next().await {
                if sample.is_ok() {
                    l.reset(&reset_topic);
                }
            }
        });
        let l = latch.clone();
        let name = service.clone();
        tokio::spawn(crate::service::serve::<SetBool, _, _>(server, node.logger(), service, move |req| {
            let message = if req.data {
                l.engage(&format!("{name} true"));
                "e-stop engaged".to_string()
            } else {
                l.reset(&name)
            };
            std::future::ready(SetBoolResponse { success: true, message })
        }));
        Ok(latch)
    }

    /// Why the latch is engaged, if it is.
    pub fn engaged(&self) -> Option<String> {
        self.state.borrow().clone()
    }

    /// Watch the latch (wakes on every change).
    pub fn subscribe(&self) -> watch::Receiver<Option<String>> {
        self.state.subscribe()
    }

    /// Engage (a no-op while engaged: the first reason is kept).
    pub fn engage(&self, source: &str) {
        let why = format!("e-stop engaged ({source})");
        let changed = self.state.send_if_modified(|s| {
            if s.is_some() {
                return false;
            }
            *s = Some(why.clone());
            true
        });
        if changed {
            self.logger.warn(&format!("{why}: holding; a reset (e_stop/reset or ~/e_stop false) clears it"));
        }
    }

    /// Clear the latch; returns what happened, for a service's response.
    pub fn reset(&self, source: &str) -> String {
        let was = self.state.send_replace(None);
        match was {
            Some(why) => {
                self.logger.info(&format!("e-stop reset ({source}); it was: {why}"));
                "e-stop reset".into()
            }
            None => "e-stop was not engaged".into(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_latch_keeps_its_first_reason_until_a_reset() {
        let l = EStop::new(Logger::stderr("test"));
        let mut rx = l.subscribe();
        assert_eq!(l.engaged(), None);
        l.engage("e_stop true");
        l.engage("~/e_stop true");
        assert_eq!(l.engaged().as_deref(), Some("e-stop engaged (e_stop true)"));
        assert!(rx.has_changed().unwrap());
        rx.mark_unchanged();
        assert_eq!(l.reset("e_stop/reset"), "e-stop reset");
        assert!(rx.has_changed().unwrap());
        assert_eq!(l.engaged(), None);
        assert_eq!(l.reset("e_stop/reset"), "e-stop was not engaged");
    }
}
