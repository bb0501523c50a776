#pragma once
// An OutputSink that keeps every declared group in memory, record by record, for tests that
// check what observers write without a file. Values are kept as doubles (the int32 and int64
// series hold indices and counts far below 2^53).

#include <map>
#include <stdexcept>
#include <string>
#include <variant>
#include <vector>

#include "core/output.hpp"

struct MemorySink final : chute::OutputSink {
  struct Group {
    chute::OutputGroup spec;
    std::map<std::string, std::vector<std::vector<double>>> records;  // series name -> one row per record
  };
  std::vector<Group> groups;
  std::map<std::string, std::vector<chute::Attribute>> attributes;

  GroupId declare(const chute::OutputGroup& g) override {
    groups.push_back({g, {}});
    return groups.size() - 1;
  }
  void append(GroupId id, std::span<const chute::Cell> record) override {
    Group& g = groups.at(id);
    if (record.size() != g.spec.series.size()) throw std::invalid_argument("MemorySink: cells != series");
    for (std::size_t k = 0; k < record.size(); ++k)
      std::visit([&](auto values) { g.records[g.spec.series[k].name].emplace_back(values.begin(), values.end()); },
                 record[k]);
  }
  void set_attributes(const std::string& path, const std::vector<chute::Attribute>& a) override { attributes[path] = a; }

  const Group& group(const std::string& path) const {
    for (const Group& g : groups)
      if (g.spec.path == path) return g;
    throw std::out_of_range("MemorySink: no group " + path);
  }
  // Every record of one series of the group at `path`.
  const std::vector<std::vector<double>>& series(const std::string& path, const std::string& name) const {
    return group(path).records.at(name);
  }
};
