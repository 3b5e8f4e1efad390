//! HDR histograms of the controller's timing: whole-run histograms for the summary and `.hgrm`
//! percentile tables, and one-second interval histograms serialised into `.hlog` interval logs
//! (HdrHistogram's V2 compressed log format, readable by its log analysers). Values recorded in ns.

use hdrhistogram::Histogram;
use hdrhistogram::serialization::V2DeflateSerializer;
use hdrhistogram::serialization::interval_log::{IntervalLogWriterBuilder, Tag};
use std::time::Duration;

pub struct Metric {
    pub name: &'static str,
    pub total: Histogram<u64>,
    interval: Histogram<u64>,
    log: Vec<u8>,
}

impl Metric {
    pub fn new(name: &'static str) -> Self {
        let h = ahc_report::hdr::new_histogram();
        Self {
            name,
            total: h.clone(),
            interval: h,
            log: Vec::new(),
        }
    }

    #[inline]
    pub fn record(&mut self, ns: u64) {
        self.total.saturating_record(ns.max(1));
        self.interval.saturating_record(ns.max(1));
    }

    /// Closes the current interval [start, start + len) into the log.
    pub fn close_interval(&mut self, start: Duration, len: Duration) {
        if self.interval.is_empty() {
            return;
        }
        let mut ser = V2DeflateSerializer::new();
        let mut w = IntervalLogWriterBuilder::new()
            .with_max_value_divisor(1000.0)
            .begin_log_with(&mut self.log, &mut ser)
            .expect("writes to memory");
        let _ = w.write_histogram(&self.interval, start, len, Tag::new(self.name));
        self.interval.reset();
    }

    /// The `.hlog` text: header, then one line per interval.
    pub fn hlog(&self, start_epoch_s: f64) -> Vec<u8> {
        let mut out = format!(
            "#[Histogram log of {} (values in ns; the max column is in µs)]\n#[StartTime: {start_epoch_s:.3} (seconds since epoch)]\n\"StartTimestamp\",\"Interval_Length\",\"Interval_Max\",\"Interval_Compressed_Histogram\"\n",
            self.name
        )
        .into_bytes();
        out.extend_from_slice(&self.log);
        out
    }

    /// The whole-run histogram in HdrHistogram's V2 encoding (`<metric>.hdr`; `ahc bench` merges it).
    pub fn hdr(&self) -> Vec<u8> {
        ahc_report::hdr::hdr_bytes(&self.total)
    }

    /// The `.hgrm` percentile table, in µs.
    pub fn hgrm(&self) -> String {
        ahc_report::hdr::hgrm(&self.total)
    }
}
