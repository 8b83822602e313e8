// Random ids and tokens from OpenSSL's generator, and SHA-256: how sessions, models and jobs
// are named and how their bearer tokens are kept (as hashes only).
#pragma once

#include <cstddef>
#include <string>

namespace mien::secrets {

std::string random_hex(size_t bytes);    // ids: 16 bytes = 128 bits
std::string random_token(size_t bytes);  // tokens: base64url of 32 random bytes
std::string sha256_hex(const std::string& text);

}  // namespace mien::secrets
