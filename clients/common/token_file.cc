#include "clients/common/token_file.h"

#include <fstream>
#include <sstream>
#include <vector>

namespace aibo::clients {

StatusOr<std::string> ReadTokenFile(const std::string& path) {
  std::ifstream in(path);
  if (!in) {
    return NotFoundError("cannot read token file '" + path +
                         "'; pass --token-file FILE (or set AIBO_TOKEN_FILE) naming a "
                         "readable file that holds your token");
  }
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream words(line);
    std::vector<std::string> w;
    for (std::string x; words >> x;) w.push_back(x);
    if (w.empty() || w[0][0] == '#') continue;
    if (w.size() == 1) return w[0];
    if (w.size() == 2) return w[1];
    break;
  }
  return InvalidArgumentError("token file '" + path +
                              "' holds no token; put the token (or \"<role> <token>\") "
                              "on its first line");
}

}  // namespace aibo::clients
