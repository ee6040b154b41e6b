// The dashboard's page and its scripts, built into the binary from
// clients/dash/web/ (a generated file defines them), so the dashboard needs
// nothing from disk or the internet at run time.
#ifndef AIBO_CLIENTS_DASH_WEB_ASSETS_H_
#define AIBO_CLIENTS_DASH_WEB_ASSETS_H_

#include <string_view>

namespace aibo::dash {

struct WebAsset {
  std::string_view path;          // "/index.html", "/dash.js", ...
  std::string_view content_type;  // "text/html; charset=utf-8", ...
  std::string_view body;
};

// The asset served at `path`, or null. "/" is "/index.html".
const WebAsset* FindWebAsset(std::string_view path);

}  // namespace aibo::dash

#endif  // AIBO_CLIENTS_DASH_WEB_ASSETS_H_
