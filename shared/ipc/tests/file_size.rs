//! The file-size bound of frictiond and hal-sim, in a process of its own (the bound holds for the
//! whole process): a shared memory object beyond it fails with EFBIG instead of ending or
//! hanging the process, an iceoryx2 port whose segment would exceed it is refused with an error,
//! and every writer of the contract's services fits under it.
#![allow(clippy::unwrap_used)] // test code: a panic is the failure report

use std::sync::atomic::{AtomicU32, Ordering};

use frictiond_contract::topic::{Message, Topic};
use frictiond_contract::{
    Ack, DaemonConfig, Keyframe, Load, LoopStats, SensorSample, Setpoint, SimTruth, Telemetry,
    TorqueCommand,
};
use frictiond_ipc::file_size::{bound_file_size, SHM_OBJECT_LIMIT};
use frictiond_ipc::services::{create_node, create_writer, open_publish_subscribe};
use iceoryx2::prelude::*;

fn bounded() {
    set_log_level_from_env_or(LogLevel::Error);
    assert_eq!(bound_file_size(SHM_OBJECT_LIMIT).unwrap(), SHM_OBJECT_LIMIT);
}

fn unique(tag: &str) -> String {
    static N: AtomicU32 = AtomicU32::new(0);
    format!(
        "fsize{}-{tag}-{}",
        std::process::id(),
        N.fetch_add(1, Ordering::Relaxed)
    )
}

#[test]
fn an_object_beyond_the_bound_fails_with_efbig_and_the_process_lives() {
    bounded();
    let path = format!("/dev/shm/{}", unique("truncate"));
    let f = std::fs::OpenOptions::new()
        .create_new(true)
        .read(true)
        .write(true)
        .open(&path)
        .unwrap();
    let within = f.set_len(SHM_OBJECT_LIMIT);
    let beyond = f.set_len(SHM_OBJECT_LIMIT + 1);
    let huge = f.set_len(1 << 50);
    std::fs::remove_file(&path).unwrap();
    within.unwrap();
    for r in [beyond, huge] {
        assert_eq!(r.unwrap_err().raw_os_error(), Some(libc::EFBIG));
    }
}

/// Creates the writer of `M` for a robot of its own; returns its topic.
fn writer_fits<M: Message>() -> Topic {
    let node = create_node("fsize-test").unwrap();
    let robot = unique("contract");
    let factory = open_publish_subscribe::<M>(&node, &robot).unwrap();
    create_writer(&node, &factory).unwrap_or_else(|e| panic!("{:?}: {e}", M::TOPIC));
    M::TOPIC
}

#[test]
fn every_writer_of_the_contract_fits_and_a_larger_segment_is_refused() {
    bounded();
    let mut covered = vec![
        writer_fits::<SensorSample>(),
        writer_fits::<TorqueCommand>(),
        writer_fits::<Telemetry>(),
        writer_fits::<LoopStats>(),
        writer_fits::<Setpoint>(),
        writer_fits::<SimTruth>(),
        writer_fits::<Keyframe>(),
        writer_fits::<DaemonConfig>(),
        writer_fits::<Load>(),
        writer_fits::<Ack>(),
    ];
    covered.sort_by_key(|t| t.index());
    assert_eq!(
        covered,
        Topic::ALL,
        "every topic's writer is created under the bound"
    );

    // A service whose data segment needs ~300 MB: 8 subscribers x 60000 samples of 648 B.
    let node = create_node("fsize-test").unwrap();
    let name = format!("frictiond-test/{}/big", unique("big"));
    let service = node
        .service_builder(&ServiceName::new(&name).unwrap())
        .publish_subscribe::<Telemetry>()
        .subscriber_max_buffer_size(60_000)
        .max_subscribers(8)
        .max_publishers(1)
        .create()
        .unwrap();
    let refused = service.publisher_builder().create();
    assert!(refused.is_err(), "a 300 MB segment was created");
    // iceoryx2 leaves the segment it could not size (zero bytes, write-only); it is ours by the
    // pid in its publisher id.
    let mine = |name: &str| {
        name.strip_suffix(".data")
            .and_then(|s| s.rsplit('_').next())
            .and_then(|id| id.parse::<u128>().ok())
            .is_some_and(|id| (id >> 64) as u32 == std::process::id())
    };
    let left: Vec<_> = std::fs::read_dir("/dev/shm")
        .unwrap()
        .filter_map(Result::ok)
        .filter(|e| e.file_name().to_str().is_some_and(mine))
        .map(|e| e.path())
        .collect();
    for p in &left {
        assert_eq!(std::fs::metadata(p).unwrap().len(), 0, "{}", p.display());
        std::fs::remove_file(p).unwrap();
    }
}

/// The hang itself, injected: a live publisher whose entry in the service's publisher list is
/// rewritten to a garbage sample count (what frictiond's load subscriber met, 2^31 here), then
/// a new subscriber. Without the bound iceoryx2 sizes the connection to it and initialises its
/// used-chunk list byte by byte (2 GiB here, billions in the hang: this test then fails on the
/// connection's size); with it the connection is refused and the subscriber is still created.
#[test]
fn a_subscriber_facing_a_garbage_sample_count_is_created_at_once() {
    bounded();
    let node = create_node("fsize-test").unwrap();
    let name = format!("frictiond-test/{}/garbage", unique("garbage"));
    let service = node
        .service_builder(&ServiceName::new(&name).unwrap())
        .publish_subscribe::<u64>()
        .create()
        .unwrap();
    let publisher = service.publisher_builder().create().unwrap();
    let id = publisher.id().value();
    let mut samples = 0;
    service.dynamic_config().list_publishers(|p| {
        samples = p.number_of_samples;
        CallbackProgression::Stop
    });
    assert!(samples > 0);

    // The service's dynamic config holds the entry: the publisher id, then (after its name and
    // node id) the sample count.
    let (path, at) = std::fs::read_dir("/dev/shm")
        .unwrap()
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "dynamic"))
        .find_map(|p| {
            let bytes = std::fs::read(&p).ok()?;
            let entry = find(&bytes, &id.to_le_bytes(), 0)?;
            let count = find(&bytes, &(samples as u64).to_le_bytes(), entry + 16)?;
            (count - entry < 1024).then_some((p, count))
        })
        .expect("the publisher's entry in a dynamic config");
    use std::os::unix::fs::FileExt;
    let garbage: u64 = 1 << 31;
    std::fs::OpenOptions::new()
        .write(true)
        .open(&path)
        .unwrap()
        .write_all_at(&garbage.to_le_bytes(), at as u64)
        .unwrap();
    let mut seen = 0;
    service.dynamic_config().list_publishers(|p| {
        seen = p.number_of_samples;
        CallbackProgression::Stop
    });
    assert_eq!(seen as u64, garbage, "the entry was rewritten");

    let start = std::time::Instant::now();
    let subscriber = service.subscriber_builder().create();
    let took = start.elapsed();
    let connection = format!("_{id}_");
    let files: Vec<_> = std::fs::read_dir("/dev/shm")
        .unwrap()
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|p| {
            p.file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| n.contains(&connection) && n.ends_with(".connection"))
        })
        .collect();
    let sizes: Vec<u64> = files
        .iter()
        .map(|p| std::fs::metadata(p).map_or(0, |m| m.len()))
        .collect();
    for p in &files {
        let _ = std::fs::remove_file(p);
    }
    assert!(subscriber.is_ok(), "{:?}", subscriber.err());
    assert!(
        sizes.iter().all(|&s| s <= SHM_OBJECT_LIMIT),
        "connection files of {sizes:?} bytes"
    );
    println!("subscriber created in {took:?}; connection files {sizes:?}");
}

fn find(haystack: &[u8], needle: &[u8], from: usize) -> Option<usize> {
    haystack
        .get(from..)?
        .windows(needle.len())
        .position(|w| w == needle)
        .map(|i| i + from)
}
