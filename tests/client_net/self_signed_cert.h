// A throwaway self-signed certificate (EC P-256, CN and SAN "localhost" and 127.0.0.1) written
// as PEM files, so the wss tests need no fixture files and no openssl command.
#pragma once

#include <string>

namespace pm::test {

// Writes cert_path and key_path; false (with a test failure added) if OpenSSL fails.
bool write_self_signed_cert(const std::string& cert_path, const std::string& key_path);

}  // namespace pm::test
