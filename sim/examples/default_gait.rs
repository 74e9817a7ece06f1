use sim::fmi::Fmu;
use sim::master::{CoSimulation, MasterConfig, resolve_parameters};
use sim::plant::{Plant, PlantConfig};
fn main() {
    let path = std::env::args().nth(1).unwrap_or("target/fmu/cpg.fmu".into());
    let sets: Vec<(String, f64)> = std::env::args().skip(2).map(|a| { let (k, v) = a.split_once('=').unwrap(); (k.to_string(), v.parse().unwrap()) }).collect();
    let fmu = Fmu::open(&path).unwrap();
    let params = resolve_parameters(fmu.model_description(), &sets).unwrap();
    let plant = Plant::new(PlantConfig::default()).unwrap();
    let mut cs = CoSimulation::new(&fmu, plant, MasterConfig::default(), "x").unwrap();
    let t0 = std::time::Instant::now();
    let m = cs.evaluate(&params).unwrap();
    println!("{:#?}\nwall {:?}", m, t0.elapsed());
}
