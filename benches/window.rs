//! Criterion benchmarks of one 10-s window's diagnosis at the node's defaults (25.6 kHz,
//! `acc_pinion_x_mps2`, 20 dB SNR, a pinion defect of S = 0.4): the whole front end, its
//! order tracking, and the eight-channel diagnosis that shares the tach's work.
//!
//! `cargo bench --bench window`. `geartwin bench --twin 1` reports the same window split by
//! stage, inside the node.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use geartwin::daq::{acquire, Channel, SensorConfig, SensorRecord};
use geartwin::diagnostics::order::{order_track, OrderTrackConfig};
use geartwin::diagnostics::pipeline::{
    diagnose, diagnose_channels, samples_per_rev, PipelineConfig, SignalInput,
};
use geartwin::diagnostics::tach::{validate_pulses, TachConfig};
use geartwin::model::{Config, GearModel};
use geartwin::twin::signatures::record_channel_input;

/// A 10-s record of `channels` with the node's sensor defaults and a pinion defect.
fn record(channels: &[Channel]) -> (Config, SensorRecord) {
    // The allocator as the `geartwin` process sets it: freed window buffers are kept.
    geartwin::twin::memory::retain_freed_memory();
    let config = Config::paper()
        .with_override("defect.gear=pinion")
        .and_then(|c| c.with_override("defect.severity=0.4"))
        .expect("default configuration with a defect");
    let model = GearModel::new(&config).expect("default configuration");
    let sensor = SensorConfig {
        snr_db: Some(20.0),
        channels: channels.iter().map(|c| c.name().to_string()).collect(),
        ..SensorConfig::default()
    };
    let record = acquire(&model, 10.0, &sensor).expect("a simulated record");
    (config, record)
}

/// Channel `channel` of `record` as the front end takes it (the tach, the configured load).
fn input<'a>(record: &'a SensorRecord, config: &Config, channel: usize) -> SignalInput<'a> {
    record_channel_input(record, config, channel).expect("a channel of the record")
}

fn one_channel(c: &mut Criterion) {
    let (config, record) = record(&[Channel::AccPinionX]);
    let cfg = PipelineConfig::default();
    let x = input(&record, &config, 0);
    let mut group = c.benchmark_group("window");
    group.sample_size(10);
    group.bench_function("diagnose_1_channel", |b| {
        b.iter(|| black_box(diagnose(&x, &cfg).expect("a diagnosis")))
    });
    let tach = validate_pulses(&record.pinion_tach_s, &TachConfig::default()).expect("pulses");
    let shaft_hz = 1.0 / tach.median_period_s();
    let ot = OrderTrackConfig {
        samples_per_rev: samples_per_rev(
            config.pinion.teeth as usize,
            shaft_hz,
            record.signals.fs_hz,
            cfg.min_samples_per_rev,
        ),
        ..OrderTrackConfig::default()
    };
    group.bench_function("order_track_pinion", |b| {
        b.iter(|| {
            black_box(
                order_track(
                    record.signals.samples(0),
                    record.signals.fs_hz,
                    record.signals.t0_s,
                    &tach,
                    &ot,
                )
                .expect("revolutions"),
            )
        })
    });
    group.finish();
}

fn eight_channels(c: &mut Criterion) {
    let (config, record) = record(&Channel::ACCELEROMETERS);
    let cfg = PipelineConfig::default();
    let inputs: Vec<SignalInput> = (0..record.signals.channels.len())
        .map(|i| input(&record, &config, i))
        .collect();
    let mut group = c.benchmark_group("window");
    group.sample_size(10);
    group.bench_function("diagnose_8_channels", |b| {
        b.iter(|| black_box(diagnose_channels(&inputs, &cfg)))
    });
    group.finish();
}

criterion_group!(benches, one_channel, eight_channels);
criterion_main!(benches);
