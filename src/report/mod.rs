//! Reports: error metrics against a reference image, the speed-against-error CSV shared with
//! the peer scripts (`benches/peers/`), and log-log plots of error against time.

pub mod csv;
pub mod metrics;
pub mod plot;
pub mod reference;

pub use metrics::{error_metrics, ErrorMetrics, RELMSE_EPSILON};
pub use reference::{load_reference, RgbImage};
