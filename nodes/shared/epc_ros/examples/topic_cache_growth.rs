//! The soak's memory growth, reduced (issue 11, section 7): RustDDS keeps up to 64 samples of
//! every topic a participant reads, whatever the readers' KeepLast depth, so a subscriber of big
//! messages grows by 64 x their size before it levels off.
//!
//! Why: RustDDS 0.15's `TopicCache` evicts only beyond `max_keep_samples` = max(history depth,
//! `ResourceLimits::max_samples`), and without a ResourceLimits policy that is 64
//! (`TopicCache::update_keep_limits`). ros2-client 0.12's `QosProfile` has no resource limits,
//! so every topic of our nodes gets the 64. `tilt_laser/points` (~0.6 MB a sweep, one per 4 s of
//! sim time) then costs up to ~40 MB in each of `cep_controller` and `click_ui`.
//!
//! This program: one participant publishes `--samples` PointCloud2 of `--kib` KiB (reliable,
//! KeepLast 2), another reads them (reliable, KeepLast 2) and takes each, one every
//! `--period-ms` (20) after the last arrived; the process's RSS is printed every 8 samples. Expect it to rise by about `--kib` per sample up to 64 samples and
//! then stay. Run it in the private namespace:
//! `launch_scripts/netns_run.sh cargo run -p epc_ros --example topic_cache_growth -- [--samples N] [--kib K] [--period-ms P]`.

use std::time::Duration;

use anyhow::Context as _;
use epc_msgs::sensor_msgs::msg::PointCloud2;
use epc_msgs::RosMessage;
use futures::StreamExt;
use ros2_client::{Context, Name, NodeName, NodeOptions};

fn rss_mib() -> f64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<f64>().ok())
        .map_or(f64::NAN, |kb| kb / 1024.0)
}

fn arg(args: &[String], name: &str, default: usize) -> anyhow::Result<usize> {
    match args.iter().position(|a| a == name) {
        Some(i) => args.get(i + 1).with_context(|| format!("{name} needs a number"))?.parse().context(name.to_string()),
        None => Ok(default),
    }
}

#[tokio::main]
async fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let samples = arg(&args, "--samples", 120)?;
    let kib = arg(&args, "--kib", 600)?;
    let period_ms = arg(&args, "--period-ms", 20)? as u64;
    let qos = epc_ros::qos::reliable_depth(2);
    let topic_name = Name::new("/", "topic_cache_probe").map_err(|e| anyhow::anyhow!("{e:?}"))?;
    let type_name = <PointCloud2 as RosMessage>::message_type_name();

    let reader_ctx = Context::new()?;
    let mut reader = reader_ctx
        .new_node(NodeName::new("/", "cache_reader").map_err(|e| anyhow::anyhow!("{e:?}"))?, NodeOptions::new())?;
    let topic = reader.create_topic(&topic_name, type_name.clone(), &qos)?;
    let sub = reader.create_subscription::<PointCloud2>(&topic, Some(qos.clone()))?;

    let writer_ctx = Context::new()?;
    let mut writer = writer_ctx
        .new_node(NodeName::new("/", "cache_writer").map_err(|e| anyhow::anyhow!("{e:?}"))?, NodeOptions::new())?;
    let wtopic = writer.create_topic(&topic_name, type_name, &qos)?;
    let publisher = writer.create_publisher::<PointCloud2>(&wtopic, Some(qos.clone()))?;

    let (tx, mut rx) = tokio::sync::mpsc::unbounded_channel();
    tokio::spawn(async move {
        let mut stream = Box::pin(sub.async_stream());
        while let Some(s) = stream.next().await {
            if s.is_ok() && tx.send(()).is_err() {
                break;
            }
        }
    });
    // Matching: publish until the reader has taken one.
    let msg = PointCloud2 {
        height: 1,
        width: (kib * 1024 / 12) as u32,
        point_step: 12,
        data: vec![7; kib * 1024],
        ..Default::default()
    };
    let matched = async {
        loop {
            let _ = publisher.async_publish(msg.clone()).await;
            if tokio::time::timeout(Duration::from_millis(200), rx.recv()).await.is_ok() {
                break;
            }
        }
    };
    tokio::time::timeout(Duration::from_secs(30), matched).await.context("the reader never matched")?;
    let base = rss_mib();
    println!("{kib} KiB samples, reader and writer KeepLast 2; RSS after matching {base:.1} MiB");
    for k in 1..=samples {
        publisher.async_publish(msg.clone()).await.map_err(|e| anyhow::anyhow!("publish: {e:?}"))?;
        tokio::time::timeout(Duration::from_secs(10), rx.recv()).await.context("sample not received")?;
        tokio::time::sleep(Duration::from_millis(period_ms)).await;
        if k % 8 == 0 {
            let rss = rss_mib();
            println!(
                "{k:4} samples taken: RSS {rss:7.1} MiB (+{:.1} MiB, {:.1} samples' worth)",
                rss - base,
                (rss - base) * 1024.0 / kib as f64
            );
        }
    }
    Ok(())
}
