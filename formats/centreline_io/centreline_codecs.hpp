// The per-encoding readers and writers behind read_centreline / write_centreline; only
// centreline_io.cpp and the codecs themselves include this.
//
// Readers return the centreline in the project frame (LPS, mm), converted from the file's frame
// (its tag, else options.file_frame). Writers receive a validated centreline already converted
// into `file_frame`, which they record in the file.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>

#include "formats/centreline.hpp"
#include "formats/centreline_io/centreline_io.hpp"
#include "formats/frame.hpp"

namespace endoproto::centreline_codec {

Centreline read_vtp(const std::filesystem::path& path, const CentrelineReadOptions& options);
void write_vtp(const std::filesystem::path& path, const Centreline& c, Frame file_frame);

Centreline read_csv(const std::filesystem::path& path, const CentrelineReadOptions& options);
void write_csv(const std::filesystem::path& path, const Centreline& c, Frame file_frame);

Centreline read_json(const std::filesystem::path& path, const CentrelineReadOptions& options);
void write_json(const std::filesystem::path& path, const Centreline& c, Frame file_frame);

Centreline read_mrk(const std::filesystem::path& path, const CentrelineReadOptions& options);
void write_mrk(const std::filesystem::path& path, const Centreline& c, Frame file_frame);

// Shortest decimal text that reads back to exactly `v` (locale-independent, unlike printf).
std::string format_double(double v);

// 'text' in single quotes, cut to 40 characters, for error messages.
std::string quote_text(std::string_view text);

// Rejects JSON nested deeper than `max_depth` before it is parsed, so that no input can exhaust
// the stack of a recursive parser or destructor.
void check_json_depth(std::string_view text, std::string_view where, int max_depth = 32);

}  // namespace endoproto::centreline_codec
