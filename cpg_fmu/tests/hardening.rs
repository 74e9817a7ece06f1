//! The export layer's limits on hostile call sequences, through the safe instance API on the CPG model
//! (the same checks run through the C ABI in tests/test_fmu_hardening.py).

use std::sync::{Arc, Mutex};
use std::time::Instant;

use cpg::model::CpgModel;
use fmi_export::{Instance, Logger, State, Status};

#[derive(Clone, Default)]
struct Log(Arc<Mutex<Vec<String>>>);

impl Logger for Log {
    fn log(&self, _instance: &str, _status: Status, _category: &str, message: &str) {
        self.0.lock().unwrap().push(message.to_string());
    }
}

impl Log {
    fn last(&self) -> String {
        self.0.lock().unwrap().last().cloned().unwrap_or_default()
    }
}

fn stepping(log: &Log) -> Instance<CpgModel, Log> {
    let guid = cpg::model_description::guid();
    let mut i = Instance::<CpgModel, Log>::new("a", &guid, log.clone(), false, None).unwrap();
    assert_eq!(i.enter_initialization_mode(), Status::Ok);
    assert_eq!(i.exit_initialization_mode(), Status::Ok);
    i
}

#[test]
fn a_huge_step_is_refused_at_once_and_the_instance_stays_usable() {
    let log = Log::default();
    let mut i = stepping(&log);
    for h in [1e6, 1e9, 1e15, 1e300, f64::MAX] {
        let t0 = Instant::now();
        assert_eq!(i.do_step(0.0, h), Status::Error, "h = {h}");
        assert!(
            t0.elapsed().as_secs_f64() < 1.0,
            "h = {h} took {:?}",
            t0.elapsed()
        );
        let m = log.last();
        assert!(
            m.contains("max_internal_steps") && m.contains("smaller"),
            "{m}"
        );
    }
    assert_eq!(i.state(), State::StepComplete);
    assert_eq!(i.do_step(0.0, 0.001), Status::Ok);
    // 1e4 s at 1 ms is 1e7 steps: exactly the default limit, allowed; one step more is not.
    let mut j = stepping(&log);
    assert_eq!(j.do_step(0.0, 10_000.001), Status::Error);
}

#[test]
fn the_step_limit_is_a_fixed_parameter() {
    let log = Log::default();
    let guid = cpg::model_description::guid();
    let mut i = Instance::<CpgModel, Log>::new("a", &guid, log.clone(), false, None).unwrap();
    assert_eq!(i.set_real(&[13], &[100.0]), Status::Ok);
    assert_eq!(i.enter_initialization_mode(), Status::Ok);
    assert_eq!(i.exit_initialization_mode(), Status::Ok);
    assert_eq!(i.do_step(0.0, 0.1), Status::Ok);
    assert_eq!(i.do_step(0.1, 0.101), Status::Error);
    assert!(
        log.last().contains("max_internal_steps = 100"),
        "{}",
        log.last()
    );
}

#[test]
fn corrupted_truncated_and_foreign_states_are_refused() {
    let log = Log::default();
    let mut i = stepping(&log);
    assert_eq!(i.do_step(0.0, 0.25), Status::Ok);
    let h = i.get_fmu_state(std::ptr::null_mut()).unwrap();
    let bytes = i.serialize_fmu_state(h).unwrap();
    // The untouched bytes come back as a state equal to the original.
    let back = i.deserialize_fmu_state(&bytes).unwrap();
    assert_eq!(i.set_fmu_state(back), Status::Ok);
    // Every 8-byte field overwritten with values that broke the old format: all refused by the checksum.
    let mut refused = 0;
    for at in (8..bytes.len() - 8).step_by(8) {
        for v in [0.0f64, 2.2e-308, f64::NAN, -1.0, 1e300] {
            let mut b = bytes.clone();
            b[at..at + 8].copy_from_slice(&v.to_le_bytes());
            if b != bytes {
                assert!(i.deserialize_fmu_state(&b).is_err(), "field at {at} = {v}");
                refused += 1;
            }
        }
    }
    assert!(refused > 100, "{refused}");
    assert!(log.last().contains("checksum"), "{}", log.last());
    for n in [0, 7, 8, 16, bytes.len() / 2, bytes.len() - 1] {
        assert!(i.deserialize_fmu_state(&bytes[..n]).is_err(), "{n} bytes");
    }
    // A wrong format version is named as such.
    let mut b = bytes.clone();
    b[8..12].copy_from_slice(&1u32.to_le_bytes());
    assert!(i.deserialize_fmu_state(&b).is_err());
    assert!(log.last().contains("format version 1"), "{}", log.last());
    // A state of another instance is refused, never dereferenced.
    let mut other = stepping(&log);
    let theirs = other.get_fmu_state(std::ptr::null_mut()).unwrap();
    assert_eq!(i.set_fmu_state(theirs), Status::Error);
    assert!(
        log.last().contains("not handed out by this instance"),
        "{}",
        log.last()
    );
    assert_eq!(i.free_fmu_state(theirs), Status::Error);
    assert_eq!(other.free_fmu_state(theirs), Status::Ok);
    // Its bytes, though, move between instances.
    let snap = other.get_fmu_state(std::ptr::null_mut()).unwrap();
    let moved = other.serialize_fmu_state(snap);
    let h2 = i.deserialize_fmu_state(&moved.unwrap()).unwrap();
    assert_eq!(i.set_fmu_state(h2), Status::Ok);
    assert_eq!(i.time(), 0.0);
}

#[test]
fn states_the_host_did_not_free_are_counted_and_freed_with_the_instance() {
    let log = Log::default();
    let mut i = stepping(&log);
    let a = i.get_fmu_state(std::ptr::null_mut()).unwrap();
    let _b = i.get_fmu_state(std::ptr::null_mut()).unwrap();
    // Updating a state in place makes no new one.
    assert_eq!(i.get_fmu_state(a).unwrap(), a);
    assert_eq!(i.outstanding_states(), 2);
    assert_eq!(i.free_fmu_state(a), Status::Ok);
    assert_eq!(
        i.free_fmu_state(a),
        Status::Error,
        "a double free is refused"
    );
    assert_eq!(i.outstanding_states(), 1);
    // Dropping the instance (fmi2FreeInstance) drops the rest; the C-level test measures the memory.
    drop(i);
}
