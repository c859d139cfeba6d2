//! The rosbag2 layout around a recording: a folder holding `<name>_0.mcap` and
//! `metadata.yaml` (format version 9, Jazzy's), each channel carrying the QoS its
//! publishers offer, so `ros2 bag info`/`ros2 bag play` and bag readers (rosbags) open it
//! as they would a bag of `ros2 bag record`, and a replay keeps the latched topics latched.

use std::path::Path;

use arm_planner_runtime::qos::QosSummary;
use serde::Serialize;

/// rosbag2's metadata format version of Jazzy.
pub const METADATA_VERSION: u32 = 9;

/// One recorded topic.
#[derive(Clone, Debug, PartialEq)]
pub struct RecordedTopic {
    /// Fully qualified, `/joint_states`.
    pub name: String,
    /// `pkg/msg/Type`.
    pub type_name: String,
    pub qos: QosSummary,
    /// `RIHS01_<hex>`, the type description hash.
    pub type_hash: String,
    pub message_count: u64,
}

/// The type description hash as rosidl writes it.
pub fn rihs01(hash: &[u8; 32]) -> String {
    let hex: String = hash.iter().map(|b| format!("{b:02x}")).collect();
    format!("RIHS01_{hex}")
}

/// The MCAP file's name inside the bag folder `dir`.
pub fn storage_file_name(dir: &Path) -> String {
    let stem = dir
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "bag".into());
    format!("{stem}_0.mcap")
}

#[derive(Serialize)]
struct Nanoseconds {
    nanoseconds: u64,
}

#[derive(Serialize)]
struct SinceEpoch {
    nanoseconds_since_epoch: u64,
}

#[derive(Serialize)]
struct Time {
    sec: i64,
    nsec: u32,
}

/// One offered QoS profile, rosbag2 v9's YAML (policy names, not numbers). The durations
/// are unspecified (0), which `ros2 bag play` reads as the default.
#[derive(Serialize)]
struct OfferedQos {
    history: &'static str,
    depth: usize,
    reliability: &'static str,
    durability: &'static str,
    deadline: Time,
    lifespan: Time,
    liveliness: &'static str,
    liveliness_lease_duration: Time,
    avoid_ros_namespace_conventions: bool,
}

fn offered(q: &QosSummary) -> OfferedQos {
    let zero = || Time { sec: 0, nsec: 0 };
    OfferedQos {
        history: if q.depth == 0 {
            "keep_all"
        } else {
            "keep_last"
        },
        depth: q.depth,
        reliability: if q.reliable {
            "reliable"
        } else {
            "best_effort"
        },
        durability: if q.transient_local {
            "transient_local"
        } else {
            "volatile"
        },
        deadline: zero(),
        lifespan: zero(),
        liveliness: "automatic",
        liveliness_lease_duration: zero(),
        avoid_ros_namespace_conventions: false,
    }
}

/// The `offered_qos_profiles` of one publisher with this profile, as YAML text (the MCAP
/// channel's metadata holds it as a string).
pub fn offered_qos_profiles(q: &QosSummary) -> String {
    serde_yaml::to_string(&vec![offered(q)])
        .expect("plain data serialises")
        .trim_end()
        .to_string()
}

#[derive(Serialize)]
struct TopicMetadata<'a> {
    name: &'a str,
    #[serde(rename = "type")]
    type_name: &'a str,
    serialization_format: &'static str,
    offered_qos_profiles: Vec<OfferedQos>,
    type_description_hash: &'a str,
}

#[derive(Serialize)]
struct TopicWithCount<'a> {
    topic_metadata: TopicMetadata<'a>,
    message_count: u64,
}

#[derive(Serialize)]
struct FileInfo<'a> {
    path: &'a str,
    starting_time: SinceEpoch,
    duration: Nanoseconds,
    message_count: u64,
}

#[derive(Serialize)]
struct BagfileInformation<'a> {
    version: u32,
    storage_identifier: &'static str,
    duration: Nanoseconds,
    starting_time: SinceEpoch,
    message_count: u64,
    topics_with_message_count: Vec<TopicWithCount<'a>>,
    compression_format: &'static str,
    compression_mode: &'static str,
    relative_file_paths: Vec<&'a str>,
    files: Vec<FileInfo<'a>>,
    custom_data: Option<()>,
    ros_distro: &'static str,
}

#[derive(Serialize)]
struct MetadataFile<'a> {
    rosbag2_bagfile_information: BagfileInformation<'a>,
}

fn information<'a>(
    file: &'a str,
    start_ns: u64,
    end_ns: u64,
    topics: &'a [RecordedTopic],
) -> BagfileInformation<'a> {
    let count = topics.iter().map(|t| t.message_count).sum();
    let duration = end_ns.saturating_sub(start_ns);
    BagfileInformation {
        version: METADATA_VERSION,
        storage_identifier: "mcap",
        duration: Nanoseconds {
            nanoseconds: duration,
        },
        starting_time: SinceEpoch {
            nanoseconds_since_epoch: start_ns,
        },
        message_count: count,
        topics_with_message_count: topics
            .iter()
            .map(|t| TopicWithCount {
                topic_metadata: TopicMetadata {
                    name: &t.name,
                    type_name: &t.type_name,
                    serialization_format: "cdr",
                    offered_qos_profiles: vec![offered(&t.qos)],
                    type_description_hash: &t.type_hash,
                },
                message_count: t.message_count,
            })
            .collect(),
        compression_format: "",
        compression_mode: "",
        relative_file_paths: vec![file],
        files: vec![FileInfo {
            path: file,
            starting_time: SinceEpoch {
                nanoseconds_since_epoch: start_ns,
            },
            duration: Nanoseconds {
                nanoseconds: duration,
            },
            message_count: count,
        }],
        custom_data: None,
        ros_distro: "jazzy",
    }
}

/// `metadata.yaml`.
pub fn metadata_yaml(file: &str, start_ns: u64, end_ns: u64, topics: &[RecordedTopic]) -> String {
    serde_yaml::to_string(&MetadataFile {
        rosbag2_bagfile_information: information(file, start_ns, end_ns, topics),
    })
    .expect("plain data serialises")
}

/// What rosbag2's MCAP storage keeps in the file's `rosbag2` metadata record
/// (`serialized_metadata`): the bag information without the outer key.
pub fn serialized_metadata(
    file: &str,
    start_ns: u64,
    end_ns: u64,
    topics: &[RecordedTopic],
) -> String {
    serde_yaml::to_string(&information(file, start_ns, end_ns, topics))
        .expect("plain data serialises")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn topic() -> RecordedTopic {
        RecordedTopic {
            name: "/scene".into(),
            type_name: "arm_planner_msgs/msg/Scene".into(),
            qos: QosSummary {
                reliable: true,
                transient_local: true,
                depth: 1,
            },
            type_hash: rihs01(&[0xab; 32]),
            message_count: 3,
        }
    }

    #[test]
    fn a_latched_topic_is_recorded_with_its_durability() {
        let yaml = offered_qos_profiles(&topic().qos);
        let back: serde_yaml::Value = serde_yaml::from_str(&yaml).unwrap();
        let p = &back[0];
        assert_eq!(p["durability"], "transient_local", "{yaml}");
        assert_eq!(p["reliability"], "reliable");
        assert_eq!(p["history"], "keep_last");
        assert_eq!(p["depth"], 1);
    }

    #[test]
    fn the_metadata_names_the_file_the_topics_and_the_counts() {
        let text = metadata_yaml("run_0.mcap", 10, 2_000_000_010, &[topic()]);
        let v: serde_yaml::Value = serde_yaml::from_str(&text).unwrap();
        let info = &v["rosbag2_bagfile_information"];
        assert_eq!(info["version"], 9);
        assert_eq!(info["storage_identifier"], "mcap");
        assert_eq!(info["relative_file_paths"][0], "run_0.mcap");
        assert_eq!(info["duration"]["nanoseconds"], 2_000_000_000u64);
        let t = &info["topics_with_message_count"][0];
        assert_eq!(t["message_count"], 3);
        assert_eq!(t["topic_metadata"]["type"], "arm_planner_msgs/msg/Scene");
        assert_eq!(
            t["topic_metadata"]["offered_qos_profiles"][0]["durability"],
            "transient_local"
        );
        assert!(t["topic_metadata"]["type_description_hash"]
            .as_str()
            .unwrap()
            .starts_with("RIHS01_abab"));
        assert_eq!(storage_file_name(Path::new("runs/demo/bag")), "bag_0.mcap");
    }
}
