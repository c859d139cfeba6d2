//! The DDS context, configured from the environment the way ROS 2 nodes are.

use ros2_client::{dds::rustdds, Context};

#[derive(Debug, thiserror::Error)]
pub enum ContextError {
    #[error("ROS_DOMAIN_ID='{0}' is not a domain id (0..=232)")]
    BadDomainId(String),
    #[error("ROS_AUTOMATIC_DISCOVERY_RANGE='{0}' is not supported (SUBNET, LOCALHOST or SYSTEM_DEFAULT)")]
    BadDiscoveryRange(String),
    #[error("cannot create the DDS participant: {0}")]
    Dds(String),
}

/// How far discovery reaches (ROS_AUTOMATIC_DISCOVERY_RANGE).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DiscoveryRange {
    Subnet,
    Localhost,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DiscoveryConfig {
    pub domain_id: u16,
    pub range: DiscoveryRange,
}

impl DiscoveryConfig {
    pub fn from_env() -> Result<Self, ContextError> {
        Self::from_vars(|k| std::env::var(k).ok())
    }

    /// `var` looks up an environment variable (injectable for tests).
    pub fn from_vars(var: impl Fn(&str) -> Option<String>) -> Result<Self, ContextError> {
        let domain_id = match var("ROS_DOMAIN_ID").map(|s| s.trim().to_string()) {
            None => 0,
            Some(s) if s.is_empty() => 0,
            Some(s) => match s.parse::<u16>() {
                Ok(id) if id <= 232 => id,
                _ => return Err(ContextError::BadDomainId(s)),
            },
        };
        let localhost_only = var("ROS_LOCALHOST_ONLY").is_some_and(|v| v.trim() == "1");
        let range = match var("ROS_AUTOMATIC_DISCOVERY_RANGE")
            .map(|s| s.trim().to_ascii_uppercase())
            .as_deref()
        {
            None | Some("") | Some("SYSTEM_DEFAULT") if localhost_only => DiscoveryRange::Localhost,
            None | Some("") | Some("SYSTEM_DEFAULT") | Some("SUBNET") => DiscoveryRange::Subnet,
            Some("LOCALHOST") => DiscoveryRange::Localhost,
            Some(other) => return Err(ContextError::BadDiscoveryRange(other.to_string())),
        };
        Ok(DiscoveryConfig { domain_id, range })
    }

    pub fn create_context(&self) -> Result<Context, ContextError> {
        let mut builder = rustdds::DomainParticipantBuilder::new(self.domain_id);
        if self.range == DiscoveryRange::Localhost {
            // Multicast and advertised locators on loopback only; peers on this host
            // are still found through rustdds' same-host SPDP announcements.
            builder = builder.with_only_networks([std::net::Ipv4Addr::LOCALHOST]);
        }
        let participant = builder
            .build()
            .map_err(|e| ContextError::Dds(e.to_string()))?;
        Context::from_domain_participant(participant).map_err(|e| ContextError::Dds(e.to_string()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cfg(vars: &[(&str, &str)]) -> Result<DiscoveryConfig, ContextError> {
        let vars: Vec<(String, String)> = vars
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect();
        DiscoveryConfig::from_vars(|k| vars.iter().find(|(n, _)| n == k).map(|(_, v)| v.clone()))
    }

    #[test]
    fn reads_domain_and_range() {
        assert_eq!(
            cfg(&[]).unwrap(),
            DiscoveryConfig {
                domain_id: 0,
                range: DiscoveryRange::Subnet
            }
        );
        let c = cfg(&[
            ("ROS_DOMAIN_ID", "42"),
            ("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST"),
        ])
        .unwrap();
        assert_eq!(
            c,
            DiscoveryConfig {
                domain_id: 42,
                range: DiscoveryRange::Localhost
            }
        );
        let c = cfg(&[("ROS_LOCALHOST_ONLY", "1")]).unwrap();
        assert_eq!(c.range, DiscoveryRange::Localhost);
        // The newer variable wins over the deprecated one.
        let c = cfg(&[
            ("ROS_LOCALHOST_ONLY", "1"),
            ("ROS_AUTOMATIC_DISCOVERY_RANGE", "SUBNET"),
        ])
        .unwrap();
        assert_eq!(c.range, DiscoveryRange::Subnet);
    }

    #[test]
    fn rejects_bad_values() {
        assert!(matches!(
            cfg(&[("ROS_DOMAIN_ID", "233")]),
            Err(ContextError::BadDomainId(_))
        ));
        assert!(matches!(
            cfg(&[("ROS_DOMAIN_ID", "x")]),
            Err(ContextError::BadDomainId(_))
        ));
        assert!(matches!(
            cfg(&[("ROS_AUTOMATIC_DISCOVERY_RANGE", "OFF")]),
            Err(ContextError::BadDiscoveryRange(_))
        ));
    }
}
