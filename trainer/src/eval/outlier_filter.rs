//! Statistical outlier removal as open3d's (spec §4 step 6): the definition lives in
//! `sarnet_renderer::point_filter`, which the dataset builder shares for the training
//! clouds of builds with a sensor model.

pub use sarnet_renderer::point_filter::{
    statistical_inliers, OUTLIER_NEIGHBOURS, OUTLIER_STD_RATIO,
};
