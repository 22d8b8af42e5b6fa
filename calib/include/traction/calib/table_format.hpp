#pragma once
// How the tables of the tools (curves files, field points and logs) may be written by a
// spreadsheet, and the options a user gives where the file does not say it.
//
// Every reader takes the separator from the header row: ',', ';' or a tab (the one that
// occurs most there; ',' on a tie). In a ';' or tab file a number may use a decimal
// comma (0,15). Header names are compared case-insensitively and may carry a unit in
// brackets or parentheses, `slip [%]` or `Omega_RL (rpm)`; empty header cells (the
// trailing cells a spreadsheet leaves) and rows whose cells are all empty are skipped.
// The units each column accepts are listed in curves_csv.hpp and field_data.hpp.
//
// Example (a German spreadsheet's export):
//   Kurve;Schlupf [%];kappa_prime
//   Bn=7;0;0
//   Bn=7;1,02;0,0307
// read with TableOptions{SlipUnit::kHeader, {{"curve", "Kurve"}, {"slip", "Schlupf"}}}.

#include <map>
#include <string>
#include <vector>

namespace traction::calib {

// The unit of slip: as the header says (`slip [%]` percent, `slip [-]` or no unit a
// fraction), or given (the header must then not say otherwise).
enum class SlipUnit { kHeader, kFraction, kPercent };

struct TableOptions {
  SlipUnit slip_unit = SlipUnit::kHeader;
  // A column's documented name -> its name in the file (without unit, any case).
  std::map<std::string, std::string> columns;
};

// Parses `--columns curve=Soil,slip=Slip` into options.columns; false with the reason
// (an item without '=', an empty name, a name given twice).
bool parse_column_names(const std::string& text, std::map<std::string, std::string>& columns,
                        std::string& error);

// Parses `--slip-unit percent|fraction`; false for anything else.
bool parse_slip_unit(const std::string& text, SlipUnit& unit);

}  // namespace traction::calib
