// JSON objects and arrays written field by field: strings escaped (RFC 8259), numbers that
// are not finite written as null, so that every report parses.
#pragma once

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <string>

namespace gls {

class JsonArray;

class JsonObject {
public:
    JsonObject& number(const char* key, double value) {
        char text[32];
        if (std::isfinite(value)) std::snprintf(text, sizeof text, "%.17g", value);
        return raw(key, std::isfinite(value) ? text : "null");
    }
    JsonObject& count(const char* key, std::uint64_t value) { return raw(key, std::to_string(value)); }
    JsonObject& integer(const char* key, std::int64_t value) { return raw(key, std::to_string(value)); }
    JsonObject& text(const char* key, const std::string& value) { return raw(key, quoted(value)); }
    JsonObject& object(const char* key, const JsonObject& value) { return raw(key, value.str()); }
    JsonObject& array(const char* key, const JsonArray& value);
    JsonObject& null(const char* key) { return raw(key, "null"); }
    JsonObject& boolean(const char* key, bool value) { return raw(key, value ? "true" : "false"); }
    std::string str() const { return "{" + body_ + "}"; }

    static std::string quoted(const std::string& value) {
        std::string out = "\"";
        for (const unsigned char c : value) {
            if (c == '"' || c == '\\') {
                out += '\\';
                out += static_cast<char>(c);
            } else if (c < 0x20) {
                char escape[8];
                std::snprintf(escape, sizeof escape, "\\u%04x", c);
                out += escape;
            } else {
                out += static_cast<char>(c);
            }
        }
        return out + "\"";
    }

private:
    JsonObject& raw(const char* key, const std::string& value) {
        if (!body_.empty()) body_ += ',';
        body_ += quoted(key) + ":" + value;
        return *this;
    }
    std::string body_;
};

class JsonArray {
public:
    JsonArray& text(const std::string& value) {
        if (!body_.empty()) body_ += ',';
        body_ += JsonObject::quoted(value);
        return *this;
    }
    JsonArray& object(const JsonObject& value) {
        if (!body_.empty()) body_ += ',';
        body_ += value.str();
        return *this;
    }
    std::string str() const { return "[" + body_ + "]"; }

private:
    std::string body_;
};

inline JsonObject& JsonObject::array(const char* key, const JsonArray& value) { return raw(key, value.str()); }

}  // namespace gls
