rosbag2_bagfile_information:
  compression_format: zstd
  compression_mode: message
  custom_data: null
  duration:
    nanoseconds: 61259517302
  files:
  - duration:
      nanoseconds: 61259517302
    message_count: 9188
    path: walk_reference_ros2.db3
    starting_time:
      nanoseconds_since_epoch: 1699999999975053904
  message_count: 9188
  relative_file_paths:
  - walk_reference_ros2.db3
  ros_distro: rosbags
  starting_time:
    nanoseconds_since_epoch: 1699999999975053904
  storage_identifier: sqlite3
  topics_with_message_count:
  - message_count: 3061
    topic_metadata:
      name: /joint_states
      offered_qos_profiles: []
      serialization_format: cdr
      type: sensor_msgs/msg/JointState
      type_description_hash: 
        RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e
  - message_count: 6127
    topic_metadata:
      name: /imu/data
      offered_qos_profiles: []
      serialization_format: cdr
      type: sensor_msgs/msg/Imu
      type_description_hash: 
        RIHS01_7d9a00ff131080897a5ec7e26e315954b8eae3353c3f995c55faf71574000b5b
  version: 9
