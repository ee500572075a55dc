//! Placeholder until the bar chart lands.
use std::path::Path;
/// A bar.
pub struct Bar {
    /// s
    pub series: String,
    /// v
    pub value: f64,
    /// lo
    pub lo: f64,
    /// hi
    pub hi: f64,
}
/// A group.
pub struct BarGroup {
    /// l
    pub label: String,
    /// b
    pub bars: Vec<Bar>,
}
/// Error.
#[derive(Debug, thiserror::Error)]
#[error("chart")]
pub struct ChartError;
/// Writes.
pub fn write_bar_chart(_p: &Path, _t: &str, _y: &str, _g: &[BarGroup]) -> Result<(), ChartError> {
    Ok(())
}
