"""What can be done with a recording (`armhand record`'s .rrd) besides looking at it:
publish it again on Zenoh (`armhand replay`) or hand it to ROS 2 and Foxglove users as a
bag (`armhand export`). Both read the raw messages the recorder keeps under `/wire`.

    rrd_rows          an .rrd's rows per entity, as plain Python values
    wire_recording    the raw messages of a recording, in the order they arrived
    replay_keys       which keys a replay may publish (never a command, lease or query key)
    replay            publishing those messages with their timing; replay_command is the CLI
    ros_definitions   the ROS 2 message definitions a bag carries (ros2msg text)
    ros_messages      armhand messages as ROS 2 messages (JointState, TFMessage, PoseStamped, Log)
    bag_metadata      the metadata.yaml of a rosbag2 directory
    export            a recording to an MCAP bag; export_command is the CLI
"""
