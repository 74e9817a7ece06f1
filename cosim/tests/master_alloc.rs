//! The master's 1 ms loop allocates nothing of its own: a co-simulation allocates exactly as much per step as the
//! plant stepped alone with the same targets (what remains is inside Rapier's pipeline, see plant_alloc.rs).

use cosim::{CoSimulation, InputSchedule, MasterConfig};
use fmi_import::Fmu;
use plant::metrics::{MetricsConfig, MetricsRecorder};
use plant::{JointTargets, Plant, PlantConfig};

#[global_allocator]
static GLOBAL: test_support::counting::Counting = test_support::counting::Counting;

use test_support::counting::count as counted;

/// Steps a plant alone through `targets`, sampling like the master does.
fn plant_alone(plant: &mut Plant, targets: &[JointTargets]) {
    plant.reset();
    let mut rec = MetricsRecorder::new(MetricsConfig::default());
    let dt = plant.config().dt;
    for (k, t) in targets.iter().enumerate() {
        if rec.is_due(k as u64, dt) {
            rec.record(&plant.sense());
        }
        plant.set_targets(t).unwrap();
        plant.step().unwrap();
    }
    rec.record(&plant.sense());
    let _ = rec.finish();
}

/// The master's allocations per evaluation minus the plant's alone, for 1 s and 2 s evaluations.
fn overhead(cosim: &mut CoSimulation) -> Vec<i64> {
    cosim.set_config(MasterConfig {
        duration: 2.0,
        ..MasterConfig::default()
    });
    let mut targets = Vec::with_capacity(2000);
    cosim
        .evaluate_observed(&[], &mut |f| targets.push(*f.targets))
        .unwrap();
    assert_eq!(targets.len(), 2000);
    let mut plant = Plant::new(PlantConfig::default()).unwrap();
    let mut overhead = vec![];
    for secs in [1.0, 2.0] {
        cosim.set_config(MasterConfig {
            duration: secs,
            ..MasterConfig::default()
        });
        let n = (secs * 1000.0) as usize;
        // Warm both up so Rapier's buffers are sized, then count.
        cosim.evaluate(&[]).unwrap();
        plant_alone(&mut plant, &targets[..n]);
        let (_, master) = counted(|| cosim.evaluate(&[]).unwrap());
        let (_, alone) = counted(|| plant_alone(&mut plant, &targets[..n]));
        eprintln!("{secs} s: co-simulation {master} allocations, plant alone {alone}");
        assert!(alone > 0, "the plant is expected to allocate inside Rapier");
        overhead.push(master as i64 - alone as i64);
    }
    overhead
}

#[test]
fn master_adds_no_allocation_per_step() {
    let fmu = Fmu::open(test_support::cpg_fmu_path()).unwrap();
    let mut cosim = CoSimulation::new(
        &fmu,
        Plant::new(PlantConfig::default()).unwrap(),
        MasterConfig::default(),
        "alloc",
    )
    .unwrap();
    // Whatever the master allocates once per evaluation (FMU reset and setup) is the same for 1 s and 2 s;
    // anything per step would show up as a difference over the extra 1000 steps.
    let plain = overhead(&mut cosim);
    assert_eq!(
        plain[1], plain[0],
        "master overhead grew with the number of steps: {plain:?}"
    );
    // The same with inputs driven over time: a drive ramp (a new value, one fmi2SetReal, every step), a turn
    // step and a gait command.
    let schedule = InputSchedule::new()
        .with("drive", "0:0.8@0.1-1.9".parse().unwrap())
        .with("turn", "0:0.5@0.5".parse().unwrap())
        .with("gait_command", "0=0,0.7=2".parse().unwrap());
    cosim.set_schedule(&schedule).unwrap();
    let driven = overhead(&mut cosim);
    assert_eq!(
        driven[1], driven[0],
        "with a schedule, master overhead grew with the number of steps: {driven:?}"
    );
}
