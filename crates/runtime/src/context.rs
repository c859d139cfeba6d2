//! The DDS context, configured from the environment the way ROS 2 nodes are: the domain
//! and discovery range, and DDS Security from an SROS2 keystore (`ROS_SECURITY_*`, read as
//! rcl reads them; ros2-client itself does not).

use std::path::{Path, PathBuf};

use ros2_client::{dds::rustdds, Context};

#[derive(Debug, thiserror::Error)]
pub enum ContextError {
    #[error("ROS_DOMAIN_ID='{0}' is not a domain id (0..=232)")]
    BadDomainId(String),
    #[error("ROS_AUTOMATIC_DISCOVERY_RANGE='{0}' is not supported (SUBNET, LOCALHOST or SYSTEM_DEFAULT)")]
    BadDiscoveryRange(String),
    #[error("cannot create the DDS participant: {0}")]
    Dds(String),
    #[error("ROS_SECURITY_ENABLE=true with ROS_SECURITY_STRATEGY=Enforce, but {0}")]
    SecurityMissing(String),
}

/// The security files of an enclave, under the names SROS2 gives them.
pub const ENCLAVE_FILES: [&str; 6] = [
    "identity_ca.cert.pem",
    "cert.pem",
    "key.pem",
    "permissions_ca.cert.pem",
    "governance.p7s",
    "permissions.p7s",
];

/// What to do when security is asked for and the enclave's files are not there.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SecurityStrategy {
    /// Refuse to start.
    Enforce,
    /// Run without security (with a warning), as rcl does.
    Permissive,
}

/// DDS Security (authentication, access control, encryption) for this node's participant.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SecurityConfig {
    /// The enclave (ROS_SECURITY_ENCLAVE_OVERRIDE; "/" by default, as rcl).
    pub enclave: String,
    /// `<keystore>/enclaves/<enclave>`: the files of [`ENCLAVE_FILES`].
    pub directory: PathBuf,
    pub strategy: SecurityStrategy,
}

impl SecurityConfig {
    pub fn from_env() -> Result<Option<Self>, ContextError> {
        Self::from_vars(|k| std::env::var(k).ok())
    }

    /// None when security is off, or missing under the permissive strategy (logged).
    pub fn from_vars(var: impl Fn(&str) -> Option<String>) -> Result<Option<Self>, ContextError> {
        let var = |k: &str| {
            var(k)
                .map(|v| v.trim().to_string())
                .filter(|v| !v.is_empty())
        };
        // rcl: exactly "true" turns it on; anything but "Enforce" is permissive.
        if var("ROS_SECURITY_ENABLE").as_deref() != Some("true") {
            return Ok(None);
        }
        let strategy = match var("ROS_SECURITY_STRATEGY").as_deref() {
            Some("Enforce") => SecurityStrategy::Enforce,
            _ => SecurityStrategy::Permissive,
        };
        let missing = |why: String| match strategy {
            SecurityStrategy::Enforce => Err(ContextError::SecurityMissing(why)),
            SecurityStrategy::Permissive => {
                tracing::warn!("DDS security is asked for but {why}: running WITHOUT security (ROS_SECURITY_STRATEGY is not Enforce)");
                Ok(None)
            }
        };
        let Some(keystore) = var("ROS_SECURITY_KEYSTORE") else {
            return missing("ROS_SECURITY_KEYSTORE is not set".into());
        };
        let enclave = var("ROS_SECURITY_ENCLAVE_OVERRIDE").unwrap_or_else(|| "/".into());
        if !enclave.starts_with('/') || enclave.split('/').any(|p| p == "..") {
            return missing(format!(
                "the enclave {enclave:?} is not an absolute enclave name"
            ));
        }
        let directory = Path::new(&keystore)
            .join("enclaves")
            .join(enclave.trim_start_matches('/'));
        let absent: Vec<&str> = ENCLAVE_FILES
            .iter()
            .copied()
            .filter(|f| !directory.join(f).is_file())
            .collect();
        if !absent.is_empty() {
            return missing(format!(
                "the enclave {enclave} has no {} in {}",
                absent.join(", "),
                directory.display()
            ));
        }
        Ok(Some(SecurityConfig {
            enclave,
            directory,
            strategy,
        }))
    }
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

    pub fn create_context(
        &self,
        security: Option<&SecurityConfig>,
    ) -> Result<Context, ContextError> {
        let mut builder = rustdds::DomainParticipantBuilder::new(self.domain_id);
        if self.range == DiscoveryRange::Localhost {
            // Multicast and advertised locators on loopback only; peers on this host
            // are still found through rustdds' same-host SPDP announcements.
            builder = builder.with_only_networks([std::net::Ipv4Addr::LOCALHOST]);
        }
        if let Some(sec) = security {
            tracing::info!(
                "DDS security on: enclave {} from {}",
                sec.enclave,
                sec.directory.display()
            );
            // SROS2 writes unencrypted PKCS#8 keys: no password.
            builder = builder.builtin_security(
                rustdds::DomainParticipantSecurityConfigFiles::with_ros_default_names(
                    &sec.directory,
                    String::new(),
                ),
            );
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

    fn sec(vars: &[(&str, &str)]) -> Result<Option<SecurityConfig>, ContextError> {
        let vars: Vec<(String, String)> = vars
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect();
        SecurityConfig::from_vars(|k| vars.iter().find(|(n, _)| n == k).map(|(_, v)| v.clone()))
    }

    #[test]
    fn security_follows_the_ros_security_variables() {
        assert_eq!(sec(&[]).unwrap(), None);
        assert_eq!(sec(&[("ROS_SECURITY_ENABLE", "false")]).unwrap(), None);
        let dir = std::env::temp_dir().join(format!("arm_planner_ks_{}", std::process::id()));
        let enclave = dir.join("enclaves/robot/sim");
        std::fs::create_dir_all(&enclave).unwrap();
        let ks = dir.display().to_string();
        let on = |strategy: &str| {
            sec(&[
                ("ROS_SECURITY_ENABLE", "true"),
                ("ROS_SECURITY_STRATEGY", strategy),
                ("ROS_SECURITY_KEYSTORE", &ks),
                ("ROS_SECURITY_ENCLAVE_OVERRIDE", "/robot/sim"),
            ])
        };
        // An enclave without its files: Enforce refuses, naming what is missing.
        let err = on("Enforce").unwrap_err().to_string();
        assert!(
            err.contains("key.pem") && err.contains("/robot/sim"),
            "{err}"
        );
        assert_eq!(on("Permissive").unwrap(), None);
        for f in ENCLAVE_FILES {
            std::fs::write(enclave.join(f), "x").unwrap();
        }
        let c = on("Enforce").unwrap().unwrap();
        assert_eq!(c.directory, enclave);
        assert_eq!(c.strategy, SecurityStrategy::Enforce);
        let no_keystore = sec(&[
            ("ROS_SECURITY_ENABLE", "true"),
            ("ROS_SECURITY_STRATEGY", "Enforce"),
        ]);
        assert!(no_keystore
            .unwrap_err()
            .to_string()
            .contains("ROS_SECURITY_KEYSTORE"));
        std::fs::remove_dir_all(dir).ok();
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
