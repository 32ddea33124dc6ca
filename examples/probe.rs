use geartwin::analysis::{simulate, RunPlan};
use geartwin::model::{Config, GearModel};
fn main() {
    let sets: Vec<String> = std::env::args().skip(1).collect();
    let mut c = Config::paper();
    for s in &sets { c = c.with_override(s).unwrap(); }
    let m = GearModel::new(&c).unwrap();
    let plan = RunPlan::from_model(&m);
    let t = std::time::Instant::now();
    let s = simulate(&m, &plan, None);
    let el = t.elapsed().as_secs_f64();
    let steps = plan.transient_steps + plan.record_steps;
    println!("steps {steps} in {el:.3}s = {:.2} Msteps/s (with tangent in record+settle)", steps as f64 / el / 1e6);
    println!("stats {:?}", s.stats);
    println!("lyap/s {:?} per forcing {:?} K {:?}", s.lyapunov_per_s(&m), s.lyapunov_per_forcing_period(&m), s.zero_one_k());
    println!("regime {}", s.regime(&m));
    for p in s.forcing_section.iter() { println!("F {:.9} {:.9}", p.p, p.p_prime); }
    let mut x = m.initial_state(); let mut clock = m.clock_at_step(0);
    let t = std::time::Instant::now();
    let n = 2_000_000u64; let mut acc = 0.0;
    for _ in 0..n { acc += m.step(&mut x, &mut clock).mesh.dte; }
    let el = t.elapsed().as_secs_f64();
    println!("plain: {:.2} Msteps/s ({acc})", n as f64 / el / 1e6);
}
