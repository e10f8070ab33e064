"""ROS orchestration: process stacks, episode workers, collection, navigation, benchmarks and tools."""
