"""Minimal ROS 2 launch file for the continuum-nav navigator on a real robot.

    ros2 launch ./continuum_nav.launch.py scenario:=my_robot.toml

Needs a full ROS 2 Jazzy install (`launch`, `launch_ros`) and `pip install "continuum-nav[ros]"`
in the Python that runs the node (or only `pip install continuum-nav` when the sourced ROS 2
install provides rclpy). The node is started as a process: `continuum-nav ros navigator` is a
console script, not a ROS package executable. Adapt the remappings to your robot's topics.
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, ExecuteProcess
from launch.substitutions import LaunchConfiguration


def generate_launch_description() -> LaunchDescription:
    scenario = LaunchConfiguration("scenario")
    return LaunchDescription([
        DeclareLaunchArgument("scenario", default_value="paper-fig11-10",
                              description="robot, estimator and navigator settings: built-in name or .toml file"),
        ExecuteProcess(
            cmd=[
                "continuum-nav", "ros", "navigator", scenario, "--ros-args",
                "-r", "__ns:=/continuum",                         # all topics under /continuum/...
                "-r", "tip_sensors:=/tracker/tips",               # your tip trackers (PoseArray, world frame)
                "-r", "obstacles/points:=/camera/obstacle_points",  # your perception (PointCloud2)
                "-r", "tendon_rates:=/actuators/tendon_rates",    # your tendon actuators (JointState)
                "-p", "navigator.gain:=2.0",                      # any scenario key
                "-p", "frame_id:=world",
            ],
            output="screen",
        ),
    ])
