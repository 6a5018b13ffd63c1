#pragma once
#include <filesystem>

namespace grainfork::analysis {

/// The figure script: $GRAINFORK_PLOT_SCRIPT if set, else scripts/plot.py of the source tree
/// this binary was built from. grainfork::Error if it does not exist.
std::filesystem::path plot_script();

/// The Python interpreter for the figures: $GRAINFORK_PYTHON if set, else /usr/bin/python3
/// (Debian's, with python3-matplotlib and python3-numpy; another python3 on PATH may lack them).
std::filesystem::path plot_python();

/// Draws the figures of a run directory (into DIR/analysis/figures/) or of an ensemble
/// directory written by analyze_ensemble (into ADIR/figures/), PNG and PDF, by running
/// `python3 scripts/plot.py DIR` with the Agg backend. The script reads only the CSV/JSON
/// outputs. grainfork::Error (with the script's exit status; its messages go to stderr) if
/// the interpreter or matplotlib is missing or the script fails. The script lists the PNG
/// files it wrote on stdout unless `quiet`. `micro`: `plot.py DIR --micro`, the
/// micro-mechanical figures from DIR/analysis/micro/ (run/MicroTables.hpp writes it).
void plot(const std::filesystem::path& dir, bool quiet = false, bool micro = false);

/// The last stage of `grainfork run`: analyze_run(dir) (the tables), then plot(dir) (the
/// figures). Never throws: a failure (unreadable directory, no matplotlib, ...) is printed on
/// stderr and returned as false, since the run's results stand without their figures. Prints
/// where the tables and figures are unless `quiet`.
bool analyze_and_plot(const std::filesystem::path& dir, bool quiet = false);

}  // namespace grainfork::analysis
