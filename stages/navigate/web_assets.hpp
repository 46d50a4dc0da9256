// The page of endoproto-navigate (web/ and the parts of its npm packages it imports), built into
// the program (embed_files.cpp writes the definition at build time), so that the program serves
// it offline with no file beside it.
#pragma once

#include <span>
#include <string_view>

namespace endoproto::navigate {

struct WebAsset {
  std::string_view path;          // URL path, "/index.html"
  std::string_view content_type;  // from the extension
  std::string_view body;          // the file's bytes
};

std::span<const WebAsset> web_assets();

// The asset served at `path` ("/" is "/index.html"); nullptr when there is none.
const WebAsset* find_web_asset(std::string_view path);

}  // namespace endoproto::navigate
