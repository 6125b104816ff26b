#pragma once
// The options of a mapping run, each described once. This table drives the YAML reader and
// writer (parseMapConfig, mapConfigToYaml), MapConfig::validate's ranges, the CLI's flags,
// config/example.yaml and docs/config.md; the defaults are MapConfig's member initializers.
// ROS parameters and Python keyword arguments go through the YAML reader, so they use the same
// names.

#include <cstddef>
#include <functional>
#include <limits>
#include <span>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include "sonomap/core/error.hpp"
#include "sonomap/pipeline/map_config.hpp"

namespace sonomap::pipeline {

/// The field an option reads and writes.
template <typename T>
using OptionField = T& (*)(MapConfig&);

/// An option whose value is one of a few names (an enum).
struct ChoiceField {
  std::vector<std::string> names;
  std::function<std::string_view(const MapConfig&)> get;
  std::function<Status(MapConfig&, std::string_view)> set;
};

using OptionAccess = std::variant<OptionField<bool>, OptionField<int>, OptionField<double>,
                                  OptionField<std::string>, OptionField<std::vector<double>>,
                                  OptionField<std::vector<std::size_t>>, ChoiceField>;

/// The valid values of a number; both ends optional. Non-finite numbers are always invalid.
struct OptionRange {
  double min = -std::numeric_limits<double>::infinity();
  double max = std::numeric_limits<double>::infinity();
  bool min_exclusive = false;
  bool max_exclusive = false;
  std::string_view note{};  ///< what special values mean ("0: off"), in messages and docs

  [[nodiscard]] bool contains(double value) const;
  /// The rule as text: ">= 1", "in (0, 1000]", "finite", with the note in parentheses.
  [[nodiscard]] std::string rule() const;
  /// The rule as users read it in --help and the docs: rule() without "finite" (no number may be
  /// NaN or inf); empty when only that is required.
  [[nodiscard]] std::string hint() const;
};

struct MapOption {
  std::string_view section;      ///< input, map, perception, realtime, output, checkpoint
  std::string_view key;          ///< YAML key within the section (units in the name)
  std::string_view description;  ///< one description: YAML comment, --help, docs/config.md
  OptionAccess access;
  /// CLI flag: one taking a value, or for a true/false option the flag that sets true. Empty:
  /// the option is set in YAML only.
  std::string_view flag{};
  std::string_view off_flag{};  ///< true/false options: the flag that sets false
  OptionRange range{};          ///< numbers and integers

  [[nodiscard]] std::string name() const;  ///< "section.key"
  /// "map.resolution_m (--resolution)": how messages name the option.
  [[nodiscard]] std::string label() const;
  /// The value in `config` as a YAML scalar or flow list that parseMapConfig reads back exactly.
  [[nodiscard]] std::string yamlValue(const MapConfig& config) const;
  /// "a number", "an integer", "true or false", "one of: a, b", ...: for messages and docs.
  [[nodiscard]] std::string typeName() const;
  /// The range as users read it (OptionRange::hint) for numbers; empty for other options and for
  /// numbers that need only be finite.
  [[nodiscard]] std::string rangeHint() const;
  /// Whether the option's value is a number (double or integer) checked against `range`.
  [[nodiscard]] bool isNumber() const;
  /// The option's number as a double (isNumber() only).
  [[nodiscard]] double numberValue(const MapConfig& config) const;
};

/// Every option, in section order, each section's keys in the order the docs list them.
[[nodiscard]] std::span<const MapOption> mapOptions();
/// The section names, in order.
[[nodiscard]] std::span<const std::string_view> mapConfigSections();
/// The option `section.key`, or nullptr.
[[nodiscard]] const MapOption* findMapOption(std::string_view section, std::string_view key);

/// config/example.yaml: every key with its default and its description as a comment.
[[nodiscard]] std::string mapConfigExampleYaml();
/// The option tables of docs/config.md (Markdown), one per section.
[[nodiscard]] std::string mapOptionsMarkdown();

}  // namespace sonomap::pipeline
