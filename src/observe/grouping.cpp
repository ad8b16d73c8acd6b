#include "observe/grouping.h"

#include <algorithm>
#include <map>

namespace cofsweep::observe {

std::vector<std::size_t> varying_columns(const std::vector<std::string>& names,
                                         const std::vector<std::vector<double>>& rows,
                                         const std::vector<std::string>& replicate_columns) {
  std::vector<std::size_t> varying;
  for (std::size_t c = 0; c < names.size(); ++c) {
    if (std::find(replicate_columns.begin(), replicate_columns.end(), names[c]) != replicate_columns.end()) continue;
    for (const auto& r : rows) {
      if (r[c] != rows.front()[c]) {
        varying.push_back(c);
        break;
      }
    }
  }
  return varying;
}

std::vector<Group> group_rows(const std::vector<std::vector<double>>& rows, const std::vector<std::size_t>& columns) {
  std::map<std::vector<double>, std::vector<std::size_t>> groups;
  for (std::size_t k = 0; k < rows.size(); ++k) {
    std::vector<double> key;
    for (std::size_t c : columns) key.push_back(rows[k][c]);
    groups[key].push_back(k);
  }
  std::vector<Group> out;
  for (auto& [key, members] : groups) out.push_back({key, std::move(members)});
  return out;
}

}  // namespace cofsweep::observe
