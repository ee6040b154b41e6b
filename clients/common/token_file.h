// Token files for aibod's clients: the bearer token a client sends as
// `authorization: Bearer <token>`.
//
// The token is the first line that is not blank or a comment (#), either
// "<token>" or aibod's own "<role> <token>" form, so a client can be given the
// daemon's token file or a file of its own. Pure function over the file;
// thread-safe.
#ifndef AIBO_CLIENTS_COMMON_TOKEN_FILE_H_
#define AIBO_CLIENTS_COMMON_TOKEN_FILE_H_

#include <string>

#include "common/status.h"

namespace aibo::clients {

// NOT_FOUND when the file cannot be read, INVALID_ARGUMENT when it holds no
// token; both messages name the file and say what to do.
StatusOr<std::string> ReadTokenFile(const std::string& path);

}  // namespace aibo::clients

#endif  // AIBO_CLIENTS_COMMON_TOKEN_FILE_H_
