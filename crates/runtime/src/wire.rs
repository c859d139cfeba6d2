//! A generated message as ros2-client sends it: services and actions take types that
//! implement its `Message`, which the generated types (another crate) cannot; this wrapper
//! serialises exactly as the message it holds.

use serde::{de::DeserializeOwned, Deserialize, Serialize};

#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(transparent)]
pub struct Wire<T>(pub T);

impl<T: Serialize + DeserializeOwned> ros2_client::Message for Wire<T> {}
