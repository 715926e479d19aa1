//! hgq_sim
