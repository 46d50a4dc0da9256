#include "stages/navigate/web_assets.hpp"

namespace endoproto::navigate {

const WebAsset* find_web_asset(std::string_view path) {
  if (path == "/") path = "/index.html";
  for (const WebAsset& a : web_assets())
    if (a.path == path) return &a;
  return nullptr;
}

}  // namespace endoproto::navigate
