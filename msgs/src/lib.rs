//! hgq_msgs
