//! The memory layout of every payload, as this build lays it out: for a process written in
//! another language (the Python package), which must lay its payloads out to the byte and
//! name them as iceoryx2 does, or it cannot open the services. `acrl layouts` prints it; the
//! Python package's tests compare its `ctypes` structures with it.

use crate::messages::*;
use iceoryx2::prelude::ZeroCopySend;
use serde::Serialize;
use std::mem::{align_of, offset_of, size_of};

/// One field of a payload.
#[derive(Debug, Clone, Serialize)]
pub struct FieldLayout {
    pub name: &'static str,
    pub offset: usize,
    pub size: usize,
}

/// One payload: its iceoryx2 type name, size, alignment and fields in order.
#[derive(Debug, Clone, Serialize)]
pub struct PayloadLayout {
    /// The Rust type's name.
    pub name: &'static str,
    /// The name iceoryx2 compares when a process opens a service.
    pub type_name: &'static str,
    pub size: usize,
    pub align: usize,
    pub fields: Vec<FieldLayout>,
}

/// The size of a field, from a pointer to it (no value of the field is needed).
fn size_of_pointee<T>(_: *const T) -> usize {
    size_of::<T>()
}

macro_rules! layout {
    ($t:ident { $($f:ident),* $(,)? }) => {{
        let probe = std::mem::MaybeUninit::<$t>::uninit();
        let base = probe.as_ptr();
        PayloadLayout {
            name: stringify!($t),
            // SAFETY: `type_name` only returns the name given in `#[type_name]`.
            type_name: unsafe { <$t as ZeroCopySend>::type_name() },
            size: size_of::<$t>(),
            align: align_of::<$t>(),
            fields: vec![$(FieldLayout {
                name: stringify!($f),
                offset: offset_of!($t, $f),
                // SAFETY: a raw pointer to a field of an uninitialized value, never read.
                size: size_of_pointee(unsafe { std::ptr::addr_of!((*base).$f) }),
            }),*],
        }
    }};
}

/// Every payload of a run's services.
pub fn payloads() -> Vec<PayloadLayout> {
    vec![
        layout!(Header { seq, t_origin_ns, t_pub_ns, flags, reserved }),
        layout!(JointState { header, theta, target, velocity, misses, joints }),
        layout!(EmgSample { header, tick, raw, s_emg, closes_tick, joints }),
        layout!(Features {
            header,
            theta,
            s_emg,
            u_theta,
            u_emg,
            active,
            n_active,
            joints,
            blocks,
            emg_age,
            reserved
        }),
        layout!(Reward { header, total, env, human, presses, source, generation, joints }),
        layout!(Action {
            header,
            a,
            mu,
            sigma,
            delta,
            h,
            h_known,
            update,
            hold,
            reward_source,
            reward_generation,
            joints,
            critics
        }),
        layout!(HumanFeedback { header, due_tick, value, kind, source, generation, joint }),
        layout!(Sources { header, reward_source, reward_generation, human_source, feedback_generation }),
        layout!(RoleStatus { header, tick, role, pid, state, generation }),
        layout!(RunInfo { header, supervisor_pid, dir_len, dir }),
        layout!(Recorded { header }),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_field_is_listed_and_none_overlaps() {
        for p in payloads() {
            let mut end = 0;
            for f in &p.fields {
                // The payloads carry explicit `reserved` fields instead of padding, so a gap
                // is a field missing from the list.
                assert_eq!(f.offset, end, "{}.{}: a gap or an overlap before it", p.name, f.name);
                end = f.offset + f.size;
            }
            assert_eq!(end, p.size, "{}: fields missing from its layout", p.name);
            assert!(p.type_name.starts_with("acrl::") || p.name == "Header", "{}: {}", p.name, p.type_name);
        }
    }
}
