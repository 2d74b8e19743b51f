//! The project's own message types as a ROS 2 interface package (`ros2/acrl_msgs`), so that
//! ROS 2 tools (`ros2 bag`, `rosbag2_py`, rqt) built with it decode a recording's `acrl_msgs`
//! topics. The `.msg` files are the recording's definitions, and a test keeps them so.

use super::schema::{GAP_ROS2MSG, GAP_SCHEMA_NAME, Recordable};
use acrl_shared::messages::{Action, EmgSample, Features, HumanFeedback, JointState, Reward, RoleStatus};

/// The package's folder in the repository.
pub const PACKAGE_DIR: &str = "ros2/acrl_msgs";

/// Every message of the package: its schema name and definition.
pub fn messages() -> Vec<(&'static str, &'static str)> {
    vec![
        (JointState::SCHEMA_NAME, JointState::ROS2MSG),
        (EmgSample::SCHEMA_NAME, EmgSample::ROS2MSG),
        (Features::SCHEMA_NAME, Features::ROS2MSG),
        (Reward::SCHEMA_NAME, Reward::ROS2MSG),
        (Action::SCHEMA_NAME, Action::ROS2MSG),
        (RoleStatus::SCHEMA_NAME, RoleStatus::ROS2MSG),
        (HumanFeedback::SCHEMA_NAME, HumanFeedback::ROS2MSG),
        (GAP_SCHEMA_NAME, GAP_ROS2MSG),
    ]
}

/// The file of a message in the package: `acrl_msgs/msg/JointState` -> `msg/JointState.msg`.
pub fn msg_file(schema_name: &str) -> String {
    let name = schema_name.rsplit('/').next().unwrap_or(schema_name);
    format!("msg/{name}.msg")
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    /// Set ACRL_BLESS=1 to write the files from the definitions after changing a message.
    #[test]
    fn the_shipped_package_holds_every_recorded_definition() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(PACKAGE_DIR);
        let bless = std::env::var_os("ACRL_BLESS").is_some();
        let cmake = std::fs::read_to_string(dir.join("CMakeLists.txt")).unwrap();
        for (schema, definition) in messages() {
            assert!(schema.starts_with("acrl_msgs/msg/"), "{schema}");
            let file = msg_file(schema);
            let path = dir.join(&file);
            if bless {
                std::fs::write(&path, definition).unwrap();
            }
            let shipped = std::fs::read_to_string(&path).unwrap_or_default();
            assert_eq!(shipped, definition, "{} differs from {schema}'s definition", path.display());
            assert!(cmake.contains(&format!("\"{file}\"")), "CMakeLists.txt does not list {file}");
        }
        let files = std::fs::read_dir(dir.join("msg")).unwrap().count();
        assert_eq!(files, messages().len(), "a .msg file in {} is of no recorded type", dir.display());
    }
}
