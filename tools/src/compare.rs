//! `sph compare A.mcap B.mcap`: are two logs the same run, bit for bit? For checking that a
//! change to the code left the results alone, or that a run does not depend on the thread
//! count, across versions whose logs differ in their headers (the log stores the resolved
//! scene, so a field added with a default changes it). Compares every frame and every stats
//! message; where frames differ, says where first and by how much.

use clap::Args;
use sph_cases::Failure;
use sph_engine::log::{decode_raw_frame, LogReader, RawFrame};
use std::path::PathBuf;

#[derive(Args, Clone)]
pub struct CompareArgs {
    /// The first log.
    pub a: PathBuf,
    /// The second log.
    pub b: PathBuf,
    /// Leave this component out of both logs' frames (repeatable), e.g. `--ignore id` to
    /// compare with a log written before particles had ids.
    #[arg(long = "ignore", value_name = "COMPONENT")]
    pub ignore: Vec<String>,
}

/// `frame` without the components named in `ignore`.
fn strip(mut frame: RawFrame, ignore: &[String]) -> RawFrame {
    for g in &mut frame.groups {
        g.components.retain(|c| !ignore.contains(c));
        g.columns.retain(|c, _| !ignore.contains(c));
    }
    frame
}

/// How one field's values differ between two frames.
struct FieldDiff {
    name: String,
    differing: usize,
    max_abs: f64,
}

/// The fields whose values differ between two frames of the same layout, or why the layouts
/// cannot be compared.
fn frame_diffs(a: &RawFrame, b: &RawFrame) -> Result<Vec<FieldDiff>, String> {
    if a.groups.len() != b.groups.len() {
        return Err(format!(
            "{} groups of particles against {}",
            a.groups.len(),
            b.groups.len()
        ));
    }
    let mut out: Vec<FieldDiff> = Vec::new();
    for (ga, gb) in a.groups.iter().zip(&b.groups) {
        if ga.components != gb.components || ga.count != gb.count {
            return Err(format!(
                "a group of {} particles with {:?} against {} with {:?}",
                ga.count, ga.components, gb.count, gb.components
            ));
        }
        for (name, ca) in &ga.columns {
            let cb = match gb.columns.get(name) {
                Some(cb) if cb.len() == ca.len() => cb,
                _ => {
                    return Err(format!(
                        "the column `{name}` differs in length or is missing"
                    ))
                }
            };
            let fields = a.fields.get(name).map_or(1, |f| f.len().max(1));
            for (i, (x, y)) in ca.iter().zip(cb).enumerate() {
                if x.to_bits() == y.to_bits() {
                    continue;
                }
                // Field names are qualified already ("velocity.x").
                let field = a
                    .fields
                    .get(name)
                    .and_then(|f| f.get(i % fields))
                    .unwrap_or(name)
                    .clone();
                let d = (x - y).abs();
                match out.iter_mut().find(|e| e.name == field) {
                    Some(e) => {
                        e.differing += 1;
                        e.max_abs = e.max_abs.max(d);
                    }
                    None => out.push(FieldDiff {
                        name: field,
                        differing: 1,
                        max_abs: d,
                    }),
                }
            }
        }
    }
    Ok(out)
}

/// Prints the comparison; true when the logs hold the same frames and stats, bit for bit.
pub fn compare(args: CompareArgs) -> Result<bool, Failure> {
    let open = |p: &PathBuf| LogReader::open(p).map_err(Failure::input);
    let (la, lb) = (open(&args.a)?, open(&args.b)?);
    let (fa, fb) = (la.frames(), lb.frames());
    if la.scene_ron() != lb.scene_ron() {
        let ra: Vec<&str> = la.scene_ron().unwrap_or("").lines().collect();
        let rb: Vec<&str> = lb.scene_ron().unwrap_or("").lines().collect();
        println!("note: the scenes differ (the results may still be the same):");
        for l in ra.iter().filter(|l| !rb.contains(l)).take(5) {
            println!("  A: {}", l.trim());
        }
        for l in rb.iter().filter(|l| !ra.contains(l)).take(5) {
            println!("  B: {}", l.trim());
        }
    }
    let mut same = fa.len() == fb.len();
    if !same {
        println!("frames: {} in A, {} in B", fa.len(), fb.len());
    }
    let mut differing = 0;
    for k in 0..fa.len().min(fb.len()) {
        let (ba, bb) = (la.frame_bytes(k), lb.frame_bytes(k));
        if ba == bb {
            continue;
        }
        let decode = |log: &LogReader, bytes: Option<&[u8]>| {
            decode_raw_frame(bytes.unwrap_or_default())
                .map(|f| strip(f, &args.ignore))
                .map_err(|m| Failure::input(format!("{}: frame {k}: {m}", log.path.display())))
        };
        let (ra, rb) = (decode(&la, ba)?, decode(&lb, bb)?);
        if !args.ignore.is_empty()
            && ra.step == rb.step
            && ra.time.to_bits() == rb.time.to_bits()
            && frame_diffs(&ra, &rb).is_ok_and(|d| d.is_empty())
        {
            continue;
        }
        same = false;
        differing += 1;
        if differing > 1 {
            continue;
        }
        println!(
            "first difference: frame {k} (A: step {}, t = {} s; B: step {}, t = {} s)",
            ra.step, ra.time, rb.step, rb.time
        );
        match frame_diffs(&ra, &rb) {
            Ok(diffs) if diffs.is_empty() => println!("  the same values (the clocks differ)"),
            Ok(diffs) => {
                for d in diffs {
                    println!(
                        "  {:<32} {:>7} values differ, by at most {:.3e}",
                        d.name, d.differing, d.max_abs
                    );
                }
            }
            Err(m) => println!("  not comparable: {m}"),
        }
    }
    if differing > 0 {
        println!(
            "frames differing: {differing} of {}",
            fa.len().min(fb.len())
        );
    }
    let (sa, sb) = (la.stats(), lb.stats());
    let stats_differing = sa.iter().zip(sb).filter(|(x, y)| x != y).count();
    if sa.len() != sb.len() || stats_differing > 0 {
        same = false;
        println!(
            "stats messages: {} in A, {} in B, {stats_differing} of the common ones differ",
            sa.len(),
            sb.len()
        );
    }
    if same {
        println!(
            "same: {} frames and {} stats messages, bit for bit",
            fa.len(),
            sa.len()
        );
    }
    Ok(same)
}
