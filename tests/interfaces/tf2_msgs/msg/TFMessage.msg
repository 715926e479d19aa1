# Vendored from ros2/geometry2 (jazzy), tf2_msgs/msg/TFMessage.msg; Apache-2.0.
geometry_msgs/TransformStamped[] transforms
