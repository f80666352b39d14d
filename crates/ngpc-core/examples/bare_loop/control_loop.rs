//! A sampled control loop written against `ngpc-core` alone: fixed-size arrays, no `Vec`, no
//! allocation, nothing of the testbed. The same order of operations as the testbed's loop
//! (measure → law → apply and hold → advance the controller's state with the applied u), so
//! a controller deployed this way commands what the testbed showed, bit for bit (a test of
//! the testbed runs this file against its own loop).

use ngpc_core::control::{ControlInput, ControlOutput, Controller, Running};
use ngpc_core::reference::Reference;

/// What the loop needs of the hardware (or of a simulation of it), with a state of `N` entries
/// in the layout of the controller's model.
pub trait Hardware<const N: usize> {
    /// The measured state.
    fn measure(&mut self) -> [f64; N];
    /// Applies `u` (after the actuator's own limit) and holds it for one control period;
    /// returns the u really applied.
    fn apply_and_hold(&mut self, u: f64) -> f64;
}

/// Runs `ticks` control periods of `period_s` from `t0_s`; `log(k, t, &out, u_applied)` sees
/// every tick. Returns the controller with its state.
pub fn run<C, H, const N: usize>(
    controller: C,
    hardware: &mut H,
    reference: &Reference,
    (t0_s, period_s, ticks): (f64, f64, usize),
    mut log: impl FnMut(usize, f64, &ControlOutput, f64),
) -> Running<C>
where
    C: Controller,
    H: Hardware<N>,
{
    let mut running = Running::new(controller);
    for k in 0..ticks {
        let t = t0_s + k as f64 * period_s;
        let x = hardware.measure();
        let r = reference.sample(t);
        let input = ControlInput {
            time_s: t,
            period_s,
            state: &x,
            reference: &r,
        };
        let out = running.update(&input);
        let applied = hardware.apply_and_hold(out.u);
        running.commit(&input, applied);
        log(k, t, &out, applied);
    }
    running
}
