// Small text helpers shared by the host's table readers (the OpenSim .sto reader, the
// joint-angle CSV reader).
#pragma once

#include <string>
#include <vector>

namespace marg_host {

/// The fields of one line between `sep` characters, with every '\r' dropped (files written on
/// Windows). Always at least one field: an empty line gives one empty field, "a,,b" three.
[[nodiscard]] std::vector<std::string> split_fields(const std::string& line, char sep);

}  // namespace marg_host
