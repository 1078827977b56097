//! The events a gateway publishes per robot (JSON on `frictiond/<host>/<robot>/events`), derived
//! from its `LoopStats`: what a cell operator wants to hear about without watching numbers.
//!
//! ```
//! use frictiond_contract::{LoopStats, STATE_ACTIVE, STATE_FAULT};
//! use frictionmon::fleet::event::{changes, Event};
//! let mut a = LoopStats::zeroed();
//! a.state = STATE_ACTIVE;
//! let mut b = a;
//! b.state = STATE_FAULT;
//! b.faults = 1;
//! let e = changes(&a, &b);
//! assert!(e.contains(&Event::State { state: "FAULT".into() }));
//! assert!(e.contains(&Event::Fault { faults: 1 }));
//! ```

use frictiond_contract::LoopStats;
use serde::{Deserialize, Serialize};

use crate::names::state_name;

/// One event.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Event {
    /// The robot's daemon publishes fresh `LoopStats` (first seen, or back after it stopped).
    Appeared,
    /// The robot's daemon stopped publishing for longer than the monitor's freshness bound.
    Lost,
    /// The state machine changed state.
    State {
        /// The new state's name.
        state: String,
    },
    /// A FAULT was entered (`faults` is the daemon's running count).
    Fault {
        /// Faults since the loop started.
        faults: u64,
    },
    /// A contact or a collision on the link side was flagged.
    Contact {
        /// Contacts since the loop started.
        contacts: u64,
        /// Collisions since the loop started.
        collisions: u64,
        /// The link named (1-based; 0: none).
        link: u32,
    },
}

/// The events between two successive `LoopStats` of one run.
pub fn changes(prev: &LoopStats, now: &LoopStats) -> Vec<Event> {
    let mut out = Vec::new();
    if now.state != prev.state {
        out.push(Event::State {
            state: state_name(now.state).to_string(),
        });
    }
    if now.faults > prev.faults {
        out.push(Event::Fault { faults: now.faults });
    }
    if now.contacts > prev.contacts || now.collisions > prev.collisions {
        out.push(Event::Contact {
            contacts: now.contacts,
            collisions: now.collisions,
            link: now.contact_link,
        });
    }
    out
}
