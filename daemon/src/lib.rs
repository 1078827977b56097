//! The control core of frictiond: the paper's equations as pure, allocation-free step functions
//! on fixed-size nalgebra types. No I/O of its own, no threads: the daemon, the tests, the
//! benchmarks and offline replay all call [`controller::Controller::step`]; the timing modes
//! wait through the [`timing::LoopIo`] the shell gives them.
//!
//! | module | what | paper |
//! |---|---|---|
//! | [`filters`] | motor velocity and torque derivative, filtered | Sec. V |
//! | [`observer`] | friction observer | eqs. (5)-(7) |
//! | [`energy`] | friction energy monitor, switch-off / scale-down | eqs. (16), (19) |
//! | [`friction`] | model-based compensation for comparison | eq. (4), Sec. VI |
//! | [`online_friction`] | eq. (4) identified online (RLS with forgetting), drift alert | eqs. (4), (7) |
//! | [`hybrid`] | identified model as feedforward on theta_d', the observer on the residual | eqs. (5)-(8), Sec. V |
//! | [`reference`] | hold, periodic, point-to-point, setpoint | Figs. 7, 10 |
//! | [`controller`] | MIMO flexible-joint controller and compensation | eqs. (8), (25), (35) |
//! | [`collision`] | link side: momentum observer, contact and collision detection, isolation, reaction | Sec. I, ref. [10], eq. (21) |
//! | [`supervisor`] | INIT / ACTIVE / FAULT state machine | |
//! | [`stream`] | which sensor samples form one stream, validated within it | |
//! | [`timing`] | the timing modes behind one trait; the grid of period mode, its phase lock, the spin window of sample mode | |
//! | [`step_bench`] | the step the benchmarks time | |
//! | [`shutdown`] | the compensation ramp after a stop request | |
//! | [`replay`] | a recording fed through [`cycle`], compared field by field | |
//! | [`snapshot`] | the cycle's state as words, for keyframes | |
//! | [`cycle`] | one cycle's decisions: stream, supervisor, step, what to publish, counters | |
//! | [`validate`] | the rules a sensor sample must pass | |
//! | [`calibration`] | friction identification of `frictiond calibrate`: sweeps, plateau means, least squares | eqs. (4), (7), (19) |

pub mod actuation;
pub mod calibration;
pub mod collision;
pub mod controller;
pub mod cycle;
pub mod energy;
pub mod filters;
pub mod friction;
pub mod hybrid;
pub mod load;
pub mod observer;
pub mod online_friction;
pub mod reference;
pub mod replay;
pub mod shutdown;
pub mod snapshot;
pub mod step_bench;
pub mod stream;
pub mod supervisor;
pub mod timing;
pub mod validate;
