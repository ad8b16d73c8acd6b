// The case table of an archive, for people: the parameters that vary across the cases
// (the swept axes), grouped, with the seed mean of tau/sigma per group; failed cases
// with their reasons; a note if a killed run left results in the journal.
#pragma once

#include <ostream>
#include <string>

namespace cofsweep::app {

void print_summary_table(std::ostream& out, const std::string& archive_path);
void print_summary_csv(std::ostream& out, const std::string& archive_path);

}  // namespace cofsweep::app
