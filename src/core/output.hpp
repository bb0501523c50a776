#pragma once
// What an observable writes, declared once: a group of time series that grows by one record at
// a time, with its fixed datasets and attributes, each series with its element type, shape per
// record, unit and description. The writer (src/io) creates and fills whatever is declared, so
// a new observable touches neither the writer nor its interface: it declares its group in
// begin() and hands one Cell per series with every record (ARCHITECTURE.md, "An observable").

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <variant>
#include <vector>

namespace chute {

enum class Element { f64, i64, i32 };

using AttributeValue = std::variant<std::string, double, std::int64_t, std::int32_t>;
struct Attribute {
  std::string name;
  AttributeValue value;
};

struct SeriesSpec {
  std::string name;
  Element element = Element::f64;
  std::vector<std::size_t> row_shape;  // the shape of one record: {} one value, {bins}, {discs}
  std::string unit;                    // written as attribute "unit" unless empty
  std::string description;             // written as attribute "description" unless empty
  std::vector<Attribute> attributes;   // any further attributes of the dataset
  // Shuffle + deflate with one record per chunk (per-disc series); else uncompressed, 1024
  // records per chunk.
  bool compress = false;
  // A record appends any number of values (a ragged list such as cluster sizes; row_shape {}).
  bool ragged = false;
};

struct FixedDataset {  // written once, at declaration
  std::string name;
  std::vector<double> values;
  std::string unit, description;
};

struct OutputGroup {
  std::string path;  // absolute, e.g. "/observables/profiles"; its parent must exist
  std::vector<Attribute> attributes;
  std::vector<FixedDataset> fixed;
  std::vector<SeriesSpec> series;
};

// One series' values in one record, in the series' element type: as many values as the record
// shape holds (any number for a ragged series).
using Cell = std::variant<std::span<const double>, std::span<const std::int64_t>, std::span<const std::int32_t>>;

class OutputSink {
 public:
  using GroupId = std::size_t;
  virtual ~OutputSink() = default;
  // Creates the group with its fixed datasets and empty series.
  virtual GroupId declare(const OutputGroup& group) = 0;
  // Appends one record: one cell per declared series, in declaration order. A cell of the wrong
  // element type or size is a bug (std::invalid_argument).
  virtual void append(GroupId group, std::span<const Cell> record) = 0;
  // Sets attributes of the group at `path`, creating it (under an existing parent) if needed:
  // for values known only when a run ends.
  virtual void set_attributes(const std::string& path, const std::vector<Attribute>& attributes) = 0;
};

}  // namespace chute
