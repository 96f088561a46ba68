//! Evaluation: plain functions over images and numbers, no rendering and no Vulkan.
//!
//! `metrics` (relMSE, MAPE, MSE against a reference), `figure` (the side-by-side comparison with
//! zoomed crops, and a crop chooser), `plot` (convergence plots), `trace` (GPU passes as a Chrome
//! trace), `profile` (GPU passes as a markdown table); `font` holds the one embedded font.

pub mod figure;
pub mod font;
pub mod metrics;
pub mod plot;
pub mod profile;
pub mod trace;

pub use figure::{auto_crops, side_by_side, CropRect, FigureLayout, CROP_COLOURS};
pub use metrics::{flux_bias, mape, mse, rel_mse, Metrics};
pub use plot::{convergence_image, convergence_plot, Series, PLOT_SIZE};
pub use profile::{pass_summary, pass_table, PassSummary};
pub use trace::{chrome_trace, write_chrome_trace};
