//! The four legs: their names, order and the signs that map the network onto the ERS-7's joints.

/// Number of legs.
pub const N_LEGS: usize = 4;
/// Leg names in the order used everywhere: fore left, fore right, hind left, hind right.
pub const LEG_NAMES: [&str; N_LEGS] = ["FL", "FR", "HL", "HR"];
/// Sign mapping the oscillator's excursion onto J1 so that stance moves the paw backward.
pub const HIP_SIGN: [f64; N_LEGS] = [1.0, 1.0, -1.0, -1.0];
/// `+1` for the left legs (FL, HL), `-1` for the right legs: the side a turn command shortens or lengthens.
pub const SIDE: [f64; N_LEGS] = [1.0, -1.0, 1.0, -1.0];

/// Is leg `i` a fore leg?
pub fn is_fore(leg: usize) -> bool {
    leg < 2
}
