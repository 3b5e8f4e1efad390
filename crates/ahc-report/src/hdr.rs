//! HDR histograms on disk, written once here for the monitor, `ahc bench` and the report page:
//! `<metric>.hdr` (HdrHistogram's V2 encoding) read back, the `.hgrm` percentile table
//! (HdrHistogram's `outputPercentileDistribution` layout) and the points of a percentile plot.
//! Values are recorded in ns and shown in µs.

use crate::ReportError;
use hdrhistogram::Histogram;
use std::path::Path;

/// The controller's timing figures the monitor records, each as `<name>.hdr`, `.hgrm`, `.hlog`
/// in the run folder, in this order (the report page reads them by these names).
pub const TIMING_METRICS: [&str; 6] = [
    "wake_lateness",
    "period",
    "compute",
    "sensor_to_actuator",
    "heave_age",
    "plant_age",
];

/// An empty histogram for a timing in ns: 1 ns to 100 s at 3 significant digits, bounded up front
/// so that recording never allocates (the monitor's and the bench's).
pub fn new_histogram() -> Histogram<u64> {
    // Constant, valid bounds: this cannot fail.
    Histogram::new_with_bounds(1, 100_000_000_000, 3).unwrap_or_else(|_| unreachable!())
}

/// A `<metric>.hdr` file.
pub fn read_hdr(path: &Path) -> Result<Histogram<u64>, ReportError> {
    let bytes = std::fs::read(path).map_err(crate::io(path))?;
    hdrhistogram::serialization::Deserializer::new()
        .deserialize(&mut bytes.as_slice())
        .map_err(|e| ReportError::Decode {
            path: path.to_path_buf(),
            why: format!("{e:?}"),
        })
}

/// The histogram in the V2 encoding (`<metric>.hdr`).
pub fn hdr_bytes(h: &Histogram<u64>) -> Vec<u8> {
    use hdrhistogram::serialization::{Serializer, V2Serializer};
    let mut out = Vec::new();
    // Into memory: it cannot fail for want of space.
    let _ = V2Serializer::new().serialize(h, &mut out);
    out
}

/// The `.hgrm` table: value (µs), percentile, count, 1/(1 − percentile), five steps per halving
/// of the distance to 100 %, then the mean, deviation, max and count.
pub fn hgrm(h: &Histogram<u64>) -> String {
    let mut s = String::from("       Value     Percentile TotalCount 1/(1-Percentile)\n\n");
    for v in h.iter_quantiles(5) {
        let q = v.quantile_iterated_to();
        let inv = if q < 1.0 {
            format!("{:14.2}", 1.0 / (1.0 - q))
        } else {
            String::new()
        };
        s.push_str(&format!(
            "{:12.3} {:14.12} {:10} {inv}\n",
            v.value_iterated_to() as f64 / 1000.0,
            q,
            v.count_since_last_iteration()
        ));
    }
    s.push_str(&format!(
        "#[Mean    = {:12.3}, StdDeviation   = {:12.3}]\n#[Max     = {:12.3}, Total count    = {:12}]\n",
        h.mean() / 1000.0,
        h.stdev() / 1000.0,
        h.max() as f64 / 1000.0,
        h.len()
    ));
    s
}

/// The percentile plot's points: (1/(1 − percentile), value µs), 100 % left out (its x is
/// infinite).
pub fn percentile_points(h: &Histogram<u64>) -> Vec<(f64, f64)> {
    h.iter_quantiles(5)
        .filter(|v| v.quantile_iterated_to() < 1.0)
        .map(|v| {
            (
                1.0 / (1.0 - v.quantile_iterated_to()),
                v.value_iterated_to() as f64 / 1000.0,
            )
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_histogram_goes_to_disk_and_back_with_its_table() {
        let mut h = Histogram::<u64>::new_with_bounds(1, 100_000_000_000, 3).unwrap();
        for ns in [20_000u64, 25_000, 30_000, 900_000] {
            h.record(ns).unwrap();
        }
        let dir = std::env::temp_dir().join(format!("ahc-hdr-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("wake_lateness.hdr");
        std::fs::write(&p, hdr_bytes(&h)).unwrap();
        let back = read_hdr(&p).unwrap();
        assert_eq!((back.len(), back.max()), (h.len(), h.max()));
        let t = hgrm(&back);
        assert!(t.starts_with("       Value     Percentile"), "{t}");
        assert!(t.contains("Total count    =            4"), "{t}");
        let pts = percentile_points(&back);
        assert!(
            pts.windows(2).all(|w| w[0].0 < w[1].0 && w[0].1 <= w[1].1),
            "{pts:?}"
        );
        std::fs::write(&p, b"not a histogram").unwrap();
        assert!(matches!(read_hdr(&p), Err(ReportError::Decode { .. })));
    }
}
