// Internal to formats (PMX and PMD readers): the after-reading check of indices against the
// tables they point into. Not part of the public API.
#pragma once

#include <fmt/format.h>

#include <cstddef>
#include <cstdint>

#include "formats/diagnostics.h"

namespace odoru::formats::detail {

// Counts indices that point outside their tables and reports them as one warning per kind.
class IndexAudit {
 public:
  IndexAudit(const char* what, const char* owner, const char* section, std::size_t offset)
      : what_(what), owner_(owner), section_(section), offset_(offset) {}

  // `limit`: the size of the table the index points into. `none_ok`: -1 means "none" (PMX's
  // signed indices). Unsigned values (PMD's) are never -1, so the flag does not matter for them.
  void check(std::int64_t value, std::size_t limit, std::size_t owner_index, bool none_ok = true) {
    if (value >= 0 && static_cast<std::uint64_t>(value) < limit) return;
    if (none_ok && value == -1) return;
    if (bad_++ == 0) {
      first_value_ = value;
      first_limit_ = limit;
      first_owner_ = owner_index;
    }
  }

  void report(Warnings& warnings) const {
    if (bad_ == 0) return;
    warnings.push_back({fmt::format("{} {} out of range; the first is {} in {} {} (its table has "
                                    "{} entries); kept as read",
                                    bad_, what_, first_value_, owner_, first_owner_, first_limit_),
                        section_, offset_, 0});
  }

 private:
  const char* what_;
  const char* owner_;
  const char* section_;
  std::size_t offset_;
  std::size_t bad_ = 0;
  std::int64_t first_value_ = 0;
  std::size_t first_limit_ = 0;
  std::size_t first_owner_ = 0;
};

}  // namespace odoru::formats::detail
