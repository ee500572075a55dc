//! Figures: bar charts of rates with their intervals and pictures of a trial (the view, the
//! scored points, the grasp and the contacts), drawn with plotters and image, on the raster
//! primitives of `raster` and the embedded font of `text`.

pub mod chart;
pub mod picture;
mod raster;
mod text;
