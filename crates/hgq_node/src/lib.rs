//! hgq_node
