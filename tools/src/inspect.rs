//! `sph inspect run.mcap`: what a log holds. Works on a complete log and on one cut short.

use clap::Args;
use sph_cases::{Failure, Registry};
use sph_engine::components::KIND_NAMES;
use sph_engine::log::{LogReader, FRAME_TOPIC};
use std::collections::BTreeMap;
use std::path::PathBuf;

#[derive(Args, Clone)]
pub struct InspectArgs {
    /// The log (`run.mcap`, or a `run.mcap.part` left by a killed run).
    pub log: PathBuf,
    /// Print the scene's RON text in full.
    #[arg(long)]
    pub ron: bool,
    /// Print a machine-readable summary (JSON) instead.
    #[arg(long)]
    pub json: bool,
}

/// Particles per kind in a frame, from the component names of its groups.
fn kinds_of(frame: &serde_json::Value) -> BTreeMap<String, u64> {
    let mut out = BTreeMap::new();
    for g in frame["groups"].as_array().into_iter().flatten() {
        let comps: Vec<&str> = g["components"]
            .as_array()
            .into_iter()
            .flatten()
            .filter_map(|c| c.as_str())
            .collect();
        // The same precedence as `kind_code`: the first kind marker found.
        let kind = KIND_NAMES[1..]
            .iter()
            .find(|k| comps.contains(k))
            .copied()
            .unwrap_or("other");
        *out.entry(kind.to_string()).or_insert(0) += g["count"].as_u64().unwrap_or(0);
    }
    out
}

pub fn inspect(_registry: &Registry, args: InspectArgs) -> Result<(), Failure> {
    let log = LogReader::open(&args.log)?;
    let frames = log.frames();
    let first: Option<serde_json::Value> = log
        .frame_bytes(0)
        .and_then(|b| serde_json::from_slice(b).ok());
    let kinds = first.as_ref().map(kinds_of).unwrap_or_default();
    let particles: u64 = kinds.values().sum();
    if args.json {
        let v = serde_json::json!({
            "scene": log.scene_name(),
            "complete": log.truncated.is_none(),
            "channels": log.channels,
            "frames": frames.len(),
            "first_frame_particles": particles,
            "first_frame_kinds": kinds,
            "stats": log.stats().len(),
        });
        println!("{}", serde_json::to_string_pretty(&v).expect("json"));
        return Ok(());
    }
    println!("log       {}", args.log.display());
    match &log.truncated {
        None => println!("state     complete"),
        Some(why) => println!("state     cut short ({why}); read up to the last complete chunk"),
    }
    if let Some(m) = log.metadata.get("scene") {
        println!(
            "scene     {} ({})",
            m.get("name").map_or("?", |s| s.as_str()),
            m.get("engine").map_or("?", |s| s.as_str())
        );
    }
    if let Some(ron) = log.scene_ron() {
        if args.ron {
            println!("{ron}");
        } else if let Some((dt, t_end, frames, stats)) = sph_cases::registry::run_settings(ron) {
            println!(
                "          dt {dt} s, t_end {t_end} s, frame every {frames} steps, stats every {stats} steps (--ron to print it)"
            );
        }
    }
    if log.format() != sph_engine::log::LOG_FORMAT {
        println!(
            "format    {} (this sph writes {}: such a log can be inspected, replayed and compared, not resumed or reported)",
            log.format(),
            sph_engine::log::LOG_FORMAT
        );
    }
    if let Some(r) = log.run_record() {
        println!(
            "run       {} steps in {:.3} s, {}{}",
            r.steps,
            r.wall_s,
            r.end,
            r.error
                .as_ref()
                .map(|e| format!(": {e}"))
                .unwrap_or_default()
        );
    }
    println!("channels");
    for (topic, c) in &log.channels {
        println!(
            "          {topic:<14} {:<20} {}/{}  {} messages",
            c.schema, c.schema_encoding, c.message_encoding, c.messages
        );
    }
    match (frames.first(), frames.last()) {
        (Some(a), Some(b)) => println!(
            "frames    {} on {FRAME_TOPIC}: steps {}..{}, t = {:.6}..{:.6} s",
            frames.len(),
            a.step,
            b.step,
            a.time,
            b.time
        ),
        _ => println!("frames    none"),
    }
    let listing: Vec<String> = kinds.iter().map(|(k, n)| format!("{n} {k}")).collect();
    println!("particles {particles} ({})", listing.join(", "));
    if let Some(last) = log.stats().last() {
        println!("stats     {} messages; the last:", log.stats().len());
        if let Some(obj) = last.as_object() {
            for (k, v) in obj {
                println!("          {k:<20} {v}");
            }
        }
    }
    Ok(())
}
