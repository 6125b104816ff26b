#include "ros_params.hpp"

#include <array>
#include <string_view>

#include <yaml-cpp/yaml.h>

namespace sonomap::ros_node {
namespace {

constexpr std::array<std::string_view, 6> kSections = {"input",    "map",    "perception",
                                                       "realtime", "output", "checkpoint"};

YAML::Node toYaml(XmlRpc::XmlRpcValue& v) {
  switch (v.getType()) {
    case XmlRpc::XmlRpcValue::TypeBoolean:
      return YAML::Node(static_cast<bool>(v));
    case XmlRpc::XmlRpcValue::TypeInt:
      return YAML::Node(static_cast<int>(v));
    case XmlRpc::XmlRpcValue::TypeDouble:
      return YAML::Node(static_cast<double>(v));
    case XmlRpc::XmlRpcValue::TypeString:
      return YAML::Node(static_cast<std::string>(v));
    case XmlRpc::XmlRpcValue::TypeArray: {
      YAML::Node seq(YAML::NodeType::Sequence);
      for (int i = 0; i < v.size(); ++i) seq.push_back(toYaml(v[i]));
      return seq;
    }
    case XmlRpc::XmlRpcValue::TypeStruct: {
      YAML::Node map(YAML::NodeType::Map);
      for (auto& [key, member] : v) map[key] = toYaml(member);
      return map;
    }
    default:
      return YAML::Node();  // dates and binary: not option values; the parser names the key
  }
}

}  // namespace

std::string paramsToYaml(XmlRpc::XmlRpcValue value) {
  YAML::Emitter out;
  out.SetDoublePrecision(17);
  out << toYaml(value);
  return out.c_str();
}

std::string configSectionsAsYaml(XmlRpc::XmlRpcValue params) {
  if (params.getType() != XmlRpc::XmlRpcValue::TypeStruct) return "";
  XmlRpc::XmlRpcValue sections;
  sections.begin();  // makes it an empty struct
  for (std::string_view name : kSections) {
    const std::string key(name);
    if (params.hasMember(key)) sections[key] = params[key];
  }
  if (sections.size() == 0) return "";
  return paramsToYaml(sections);
}

}  // namespace sonomap::ros_node
