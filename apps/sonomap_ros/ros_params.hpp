#pragma once
// The node's map options come from its private ROS parameters under the names of the YAML config
// (~map/resolution_m, ~perception/model, ~realtime/enabled, ...; config/example.yaml).

#include <string>

#include <xmlrpcpp/XmlRpcValue.h>

namespace sonomap::ros_node {

/// The config sections (input, map, perception, realtime, output, checkpoint) of the node's
/// private parameter tree `params` as YAML text, for the config parser (which checks every key,
/// type and range as for a YAML file); "" if there are none. Other members are node parameters.
[[nodiscard]] std::string configSectionsAsYaml(XmlRpc::XmlRpcValue params);

/// `value` as YAML text (a struct as a map, an array as a sequence).
[[nodiscard]] std::string paramsToYaml(XmlRpc::XmlRpcValue value);

}  // namespace sonomap::ros_node
