//! The stats a resumed run's log held before the restored step, as a resource.
//!
//! Particles and clock come back bit for bit from a frame; what a system derived from earlier
//! steps (a steady-state test's windows, a maximum so far) does not live in the particles. A
//! system that logs what it needs in the stats channel can rebuild that history from this
//! resource in its `start`, so that a resumed run decides as the uninterrupted run would.

use serde_json::Value;

#[derive(Clone, Debug, Default)]
pub struct LoggedStats {
    records: Vec<serde_json::Map<String, Value>>,
}

impl LoggedStats {
    /// The records of `stats` (a log's stats channel, in log order) logged before `step`.
    pub fn before<'a>(stats: impl IntoIterator<Item = &'a Value>, step: u64) -> Self {
        let records = stats
            .into_iter()
            .filter_map(|v| v.as_object())
            .filter(|o| {
                o.get("step")
                    .and_then(Value::as_u64)
                    .is_some_and(|s| s < step)
            })
            .cloned()
            .collect();
        LoggedStats { records }
    }

    /// (step, time, value) of `key` in every record that holds it, in log order.
    pub fn series(&self, key: &str) -> Vec<(u64, f64, f64)> {
        self.records
            .iter()
            .filter_map(|o| {
                Some((
                    o.get("step")?.as_u64()?,
                    o.get("time")?.as_f64()?,
                    o.get(key)?.as_f64()?,
                ))
            })
            .collect()
    }

    /// The last logged value of `key`.
    pub fn last(&self, key: &str) -> Option<f64> {
        self.series(key).last().map(|s| s.2)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keeps_the_records_before_the_step_and_reads_series() {
        let stats: Vec<Value> = [
            r#"{"step": 0, "time": 0.0, "e": 1.5}"#,
            r#"{"step": 200, "time": 0.1, "e": 0.1000000000000001, "m": 3}"#,
            r#"{"step": 400, "time": 0.2, "e": 2.0}"#,
        ]
        .iter()
        .map(|s| serde_json::from_str(s).unwrap())
        .collect();
        let l = LoggedStats::before(&stats, 400);
        assert_eq!(
            l.series("e"),
            [(0, 0.0, 1.5), (200, 0.1, 0.1000000000000001)]
        );
        assert_eq!(l.last("m"), Some(3.0));
        assert_eq!(l.last("absent"), None);
    }
}
