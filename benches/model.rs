//! Criterion benchmarks of the model's inner loop and of one steady-state run.
//!
//! `cargo bench --bench model`. `geartwin bench` reports the same figures as plain numbers
//! (steps per second, real-time factor, sweep wall time).

use criterion::{black_box, criterion_group, criterion_main, Criterion, Throughput};
use geartwin::analysis::{simulate, RunPlan};
use geartwin::model::{Config, Ensemble, GearModel};

const STEPS: u64 = 100_000;

fn rk4_steps(c: &mut Criterion) {
    let model = GearModel::new(&Config::paper()).expect("default configuration");
    let mut group = c.benchmark_group("rk4");
    group.throughput(Throughput::Elements(STEPS));
    group.bench_function("step", |b| {
        let mut x = model.initial_state();
        let mut clock = model.clock_at_step(0);
        b.iter(|| {
            for _ in 0..STEPS {
                black_box(model.step(&mut x, &mut clock));
            }
        })
    });
    // The same number of lane-steps (STEPS / 4 steps of 4 lanes), so the throughputs compare.
    group.bench_function("ensemble_4_lanes", |b| {
        let models: Vec<GearModel> = ["none", "wheel", "pinion", "pinion"]
            .iter()
            .zip(["0", "0.3", "0.5", "0.8"])
            .map(|(gear, severity)| {
                let config = Config::paper()
                    .with_override(&format!("defect.gear={gear}"))
                    .and_then(|c| c.with_override(&format!("defect.severity={severity}")))
                    .expect("default configuration with a defect");
                GearModel::new(&config).expect("default configuration")
            })
            .collect();
        let mut ensemble = Ensemble::<4>::new(&models).expect("lanes of one model");
        b.iter(|| {
            for _ in 0..STEPS / 4 {
                black_box(ensemble.step());
            }
        })
    });
    group.bench_function("step_with_tangent", |b| {
        let mut x = model.initial_state();
        let mut clock = model.clock_at_step(0);
        let mut tangent = [[1e-3; 14]];
        b.iter(|| {
            for _ in 0..STEPS {
                black_box(model.step_with_tangents(&mut x, &mut tangent, &mut clock));
            }
            tangent[0].iter_mut().for_each(|v| *v = 1e-3);
        })
    });
    group.finish();
}

fn steady_state_run(c: &mut Criterion) {
    let model = GearModel::new(&Config::paper()).expect("default configuration");
    let mut plan = RunPlan::from_model(&model);
    plan.keep_timeseries = false;
    let mut group = c.benchmark_group("simulate");
    group.sample_size(10);
    group.throughput(Throughput::Elements(
        plan.transient_steps + plan.record_steps,
    ));
    group.bench_function("default_run_with_lyapunov", |b| {
        b.iter(|| black_box(simulate(&model, &plan, None).stats))
    });
    group.finish();
}

criterion_group!(benches, rk4_steps, steady_state_run);
criterion_main!(benches);
