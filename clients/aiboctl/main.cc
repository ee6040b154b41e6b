// aiboctl: see aiboctl.h and README.md.
#include <iostream>
#include <string>
#include <vector>

#include "clients/aiboctl/aiboctl.h"

int main(int argc, char** argv) {
  std::vector<std::string> args(argv + 1, argv + argc);
  return aibo::aiboctl::Run(args, std::cout, std::cerr);
}
