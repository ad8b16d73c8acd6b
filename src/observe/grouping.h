// Which parameters a set of cases sweeps, and the cases grouped by them: the grouping the
// summary table and the plots share. Cases that differ in any swept value (a normal
// stress, a friction) are never in one group, so nothing of different stress is averaged.
#pragma once

#include <cstddef>
#include <string>
#include <utility>
#include <vector>

namespace cofsweep::observe {

// The columns whose value is not the same in every row, in column order; columns named
// in `replicate_columns` (the seed: replicas, not an axis) are left out.
std::vector<std::size_t> varying_columns(const std::vector<std::string>& names,
                                         const std::vector<std::vector<double>>& rows,
                                         const std::vector<std::string>& replicate_columns = {"seed"});

struct Group {
  std::vector<double> key;           // the values of the grouping columns
  std::vector<std::size_t> members;  // row indices, in row order
};
// Rows grouped by their values in `columns`, groups in ascending key order.
std::vector<Group> group_rows(const std::vector<std::vector<double>>& rows, const std::vector<std::size_t>& columns);

}  // namespace cofsweep::observe
