/* The step codec: the four messages of every lockstep step (ODOMETRY,
 * SET_POSITION_TARGET_LOCAL_NED, HIL_ACTUATOR_CONTROLS, DEBUG_FLOAT_ARRAY) built from their
 * values, framed as MAVLink 2 and read back, in C. The Python twins are the reference and the
 * tests hold the two to the same bytes and values: codec.py (_odometry_args,
 * odometry_from_message, _actuator_args, actuator_from_message, _internals_args,
 * internals_from_message), setpoints.py (_setpoint_args, setpoint_from_message) and
 * step_packets.py (read_packet). Loaded by step_codec.py with ctypes.
 *
 * Framing stays in Python (step_packets.frame: with pymavlink's compiled CRC a ctypes call
 * costs more than it saves). Every builder takes its values packed little-endian in one
 * buffer (one ctypes argument: each further one costs ~0.15 µs) and returns the payload
 * length, or -1 where its Python twin raises (a value that does not fit its field); qc_read
 * returns 0 for anything but an unsigned, well-formed step message whose content reads
 * plainly (Python then decides, counts and says why). No input makes either read or write
 * outside the buffers given (out: 256 bytes). */

#include <float.h>
#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#define EXPORT __attribute__((visibility("default")))

enum {
    MAGIC = 0xFD,
    HEADER_BYTES = 10,
    CRC_BYTES = 2,
    ODOMETRY_ID = 331, ODOMETRY_CRC = 91, ODOMETRY_BYTES = 233,
    SETPOINT_ID = 84, SETPOINT_CRC = 143, SETPOINT_BYTES = 53,
    ACTUATOR_ID = 93, ACTUATOR_CRC = 47, ACTUATOR_BYTES = 81,
    DEBUG_ID = 350, DEBUG_CRC = 232, DEBUG_BYTES = 252,
    FRAME_LOCAL_NED = 1, FRAME_BODY_FRD = 12, ESTIMATOR_MOCAP = 6, QUALITY_PERCENT = 100,
    COVARIANCE_LEN = 21, CONTROL_CHANNELS = 16, ROTORS = 4, DEBUG_LEN = 58, INTERNALS_LEN = 11,
    LOCKSTEP_FLAG = 1, MODE_ARMED = 128, MODE_GUIDED = 8, MODE_HIL = 32,
    INTERNALS_ARRAY_ID = 1, NAME_BYTES = 10
};
static const char INTERNALS_NAME[] = "QCS_CTRL";
static const double YAW_OFFSET_RAD = 1.5707963267948966; /* math.pi / 2 */
static const double MIN_QUATERNION_NORM = 1e-6;
static const double FRACTION_TOLERANCE = 1e-9;

/* -- little-endian fields --------------------------------------------------------------- */
static void put_u16(uint8_t *p, uint16_t v) { p[0] = (uint8_t)v; p[1] = (uint8_t)(v >> 8); }
static void put_u32(uint8_t *p, uint32_t v) {
    for (int i = 0; i < 4; i++) p[i] = (uint8_t)(v >> (8 * i));
}
static void put_u64(uint8_t *p, uint64_t v) {
    for (int i = 0; i < 8; i++) p[i] = (uint8_t)(v >> (8 * i));
}
static void put_f32(uint8_t *p, double v) {
    float f = (float)v; /* round to nearest, as struct.pack('<f') */
    uint32_t bits;
    memcpy(&bits, &f, sizeof bits);
    put_u32(p, bits);
}
static uint32_t get_u32(const uint8_t *p) {
    return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}
static uint64_t get_u64(const uint8_t *p) { return get_u32(p) | (uint64_t)get_u32(p + 4) << 32; }
static double get_f64(const uint8_t *p) {
    uint64_t bits = get_u64(p);
    double d;
    memcpy(&d, &bits, sizeof d);
    return d;
}
static void put_f64(uint8_t *p, double v) {
    uint64_t bits;
    memcpy(&bits, &v, sizeof bits);
    put_u64(p, bits);
}
static void get_f64s(const uint8_t *p, double *values, int count) {
    for (int i = 0; i < count; i++) values[i] = get_f64(p + 8 * i);
}
static double get_f32(const uint8_t *p) {
    uint32_t bits = get_u32(p);
    float f;
    memcpy(&f, &bits, sizeof f);
    return (double)f;
}

/* check_float32_fields: finite and within a float32 (NaN fails too) */
static int fits_float32(const double *values, int count) {
    for (int i = 0; i < count; i++)
        if (!(fabs(values[i]) <= FLT_MAX)) return 0;
    return 1;
}

/* -- CRC-16/MCRF4XX (MAVLink's x25crc), then the message's CRC_EXTRA -------------------- */
static uint16_t crc_add(uint16_t crc, uint8_t byte) {
    uint8_t tmp = byte ^ (uint8_t)(crc & 0xFF);
    tmp ^= (uint8_t)(tmp << 4);
    return (uint16_t)((crc >> 8) ^ ((uint16_t)tmp << 8) ^ ((uint16_t)tmp << 3) ^ (tmp >> 4));
}

EXPORT uint16_t qc_crc(const uint8_t *data, int length, int crc_extra) {
    uint16_t crc = 0xFFFF;
    for (int i = 0; i < length; i++) crc = crc_add(crc, data[i]);
    return crc_add(crc, (uint8_t)crc_extra);
}

static int crc_extra_of(uint32_t msg_id, int *full_bytes) {
    switch (msg_id) {
    case ODOMETRY_ID: *full_bytes = ODOMETRY_BYTES; return ODOMETRY_CRC;
    case SETPOINT_ID: *full_bytes = SETPOINT_BYTES; return SETPOINT_CRC;
    case ACTUATOR_ID: *full_bytes = ACTUATOR_BYTES; return ACTUATOR_CRC;
    case DEBUG_ID: *full_bytes = DEBUG_BYTES; return DEBUG_CRC;
    default: return -1;
    }
}

/* -- builders: the payloads of codec.py's and setpoints.py's *_wire -------------------- */

/* in: time_usec (u64), then position (3) [m], velocity (3) [m/s], Euler angles (3) [rad],
 * body rates (3) [rad/s] (f64), world ENU / body FLU; the payload in NED / FRD as
 * _odometry_args. */
EXPORT int qc_odometry_payload(const uint8_t *in, uint8_t *out) {
    uint64_t time_us = get_u64(in);
    double s[12];
    get_f64s(in + 8, s, 12);
    double x = s[0], y = s[1], z = s[2], vx = s[3], vy = s[4], vz = s[5];
    double phi = s[6], theta = s[7], psi = s[8], p = s[9], q = s[10], r = s[11];
    double cr = cos(phi), sr = sin(phi), cp = cos(theta), sp = sin(theta);
    double cy = cos(psi), sy = sin(psi);
    double forward = cy * cp * vx + sy * cp * vy - sp * vz;
    double left = (cy * sp * sr - sy * cr) * vx + (sy * sp * sr + cy * cr) * vy + cp * sr * vz;
    double up = (cy * sp * cr + sy * sr) * vx + (sy * sp * cr - cy * sr) * vy + cp * cr * vz;
    double wire[9] = {y, x, -z, forward, -left, -up, p, -q, -r};
    if (!fits_float32(wire, 9)) return -1;
    double c1 = cos(0.5 * phi), s1 = sin(0.5 * phi), c2 = cos(0.5 * theta), s2 = sin(0.5 * theta);
    double c3 = cos(0.5 * psi), s3 = sin(0.5 * psi);
    double w = c1 * c2 * c3 + s1 * s2 * s3, qx = s1 * c2 * c3 - c1 * s2 * s3;
    double qy = c1 * s2 * c3 + s1 * c2 * s3, qz = c1 * c2 * s3 - s1 * s2 * c3;
    double sign = w + qz < 0.0 ? -sqrt(0.5) : sqrt(0.5);
    double quaternion[4] = {sign * (w + qz), sign * (qx + qy), sign * (qx - qy), sign * (w - qz)};
    memset(out, 0, ODOMETRY_BYTES);
    put_u64(out, time_us);
    for (int i = 0; i < 3; i++) put_f32(out + 8 + 4 * i, wire[i]);
    for (int i = 0; i < 4; i++) put_f32(out + 20 + 4 * i, quaternion[i]);
    for (int i = 3; i < 9; i++) put_f32(out + 36 + 4 * (i - 3), wire[i]);
    put_f32(out + 60, NAN); /* pose covariance: unknown (NaN), the rest 0 */
    put_f32(out + 60 + 4 * COVARIANCE_LEN, NAN);
    out[228] = FRAME_LOCAL_NED;
    out[229] = FRAME_BODY_FRD;
    out[231] = ESTIMATOR_MOCAP;
    out[232] = QUALITY_PERCENT;
    return ODOMETRY_BYTES;
}

/* in: target system, target component (u32), then time [s], position (3), velocity (3),
 * acceleration (3), yaw, yaw rate (f64), world ENU; the payload in NED as _setpoint_args
 * (time_boot_ms = round(round(time * 1e6) / 1000)). */
EXPORT int qc_setpoint_payload(const uint8_t *in, uint8_t *out) {
    uint32_t target_system = get_u32(in), target_component = get_u32(in + 4);
    double row[12];
    get_f64s(in + 8, row, 12);
    double time_s = row[0];
    if (!(isfinite(time_s) && time_s >= 0.0) || !(time_s * 1e6 < 9007199254740992.0)) return -1;
    double time_ms = rint(rint(time_s * 1e6) / 1000.0);
    if (time_ms > 4294967295.0) return -1;
    const double *v = row + 1;
    double wire[11] = {v[1], v[0], -v[2], v[4], v[3], -v[5], v[7], v[6], -v[8],
                       YAW_OFFSET_RAD - v[9], -v[10]};
    if (!fits_float32(wire, 11)) return -1;
    memset(out, 0, SETPOINT_BYTES);
    put_u32(out, (uint32_t)time_ms);
    for (int i = 0; i < 11; i++) put_f32(out + 4 + 4 * i, wire[i]);
    out[50] = (uint8_t)target_system;
    out[51] = (uint8_t)target_component;
    out[52] = FRAME_LOCAL_NED;
    return SETPOINT_BYTES;
}

/* in: time_usec (u64), lockstep, armed (u32), then f_i / f_max of the 4 rotors (f64),
 * clipped to [0, 1] as _actuator_args clips. */
EXPORT int qc_actuator_payload(const uint8_t *in, uint8_t *out) {
    uint64_t time_us = get_u64(in);
    uint32_t lockstep = get_u32(in + 8), armed = get_u32(in + 12);
    double fractions[ROTORS];
    get_f64s(in + 16, fractions, ROTORS);
    for (int i = 0; i < ROTORS; i++) {
        double f = fractions[i];
        if (!isfinite(f) || !(-FRACTION_TOLERANCE <= f && f <= 1.0 + FRACTION_TOLERANCE))
            return -1;
    }
    memset(out, 0, ACTUATOR_BYTES);
    put_u64(out, time_us);
    put_u64(out + 8, lockstep ? LOCKSTEP_FLAG : 0);
    for (int i = 0; i < ROTORS; i++) {
        double f = 0.0 > fractions[i] ? 0.0 : fractions[i]; /* min(max(f, 0.0), 1.0) */
        put_f32(out + 16 + 4 * i, 1.0 < f ? 1.0 : f);
    }
    out[80] = (uint8_t)(MODE_HIL | (armed ? MODE_ARMED | MODE_GUIDED : 0));
    return ACTUATOR_BYTES;
}

/* in: time_usec (u64), then codec.INTERNALS_LAYOUT's 11 values (f64; NaN: not applicable);
 * QCS_CTRL, array id 1. */
EXPORT int qc_internals_payload(const uint8_t *in, uint8_t *out) {
    uint64_t time_us = get_u64(in);
    double values[INTERNALS_LEN];
    get_f64s(in + 8, values, INTERNALS_LEN);
    for (int i = 0; i < INTERNALS_LEN; i++)
        if (values[i] == values[i] && !(fabs(values[i]) <= FLT_MAX)) return -1;
    memset(out, 0, DEBUG_BYTES);
    put_u64(out, time_us);
    put_u16(out + 8, INTERNALS_ARRAY_ID);
    memcpy(out + 10, INTERNALS_NAME, sizeof INTERNALS_NAME - 1);
    for (int i = 0; i < INTERNALS_LEN; i++) put_f32(out + 20 + 4 * i, values[i]);
    return DEBUG_BYTES;
}

/* -- reader ----------------------------------------------------------------------------- */

/* odometry_from_message: values = position (3), velocity (3), Euler angles (3), body rates
 * (3), world ENU / body FLU; 0 where Python raises. */
static int read_odometry(const uint8_t *m, double *values) {
    if (m[228] != FRAME_LOCAL_NED) return 0;
    double f[13];
    for (int i = 0; i < 13; i++) {
        f[i] = get_f32(m + 8 + 4 * i);
        if (!isfinite(f[i])) return 0;
    }
    double north = f[0], east = f[1], down = f[2], w = f[3], x = f[4], y = f[5], z = f[6];
    double u = f[7], v = f[8], d = f[9], p = f[10], q = f[11], r = f[12];
    double norm = sqrt(w * w + x * x + y * y + z * z);
    if (norm < MIN_QUATERNION_NORM) return 0;
    w = w / norm, x = x / norm, y = y / norm, z = z / norm;
    if (m[229] == FRAME_BODY_FRD) { /* R(q) v: body FRD -> local NED */
        double xx = x * x, yy = y * y, zz = z * z, xy = x * y, xz = x * z, yz = y * z;
        double wx = w * x, wy = w * y, wz = w * z;
        double nu = (1.0 - 2.0 * (yy + zz)) * u + 2.0 * (xy - wz) * v + 2.0 * (xz + wy) * d;
        double nv = 2.0 * (xy + wz) * u + (1.0 - 2.0 * (xx + zz)) * v + 2.0 * (yz - wx) * d;
        double nd = 2.0 * (xz - wy) * u + 2.0 * (yz + wx) * v + (1.0 - 2.0 * (xx + yy)) * d;
        u = nu, v = nv, d = nd;
    } else if (m[229] != FRAME_LOCAL_NED) {
        return 0;
    }
    double qw = w + z, qx = x + y, qy = x - y, qz = w - z;
    double half_norm2 = 0.5 * (qw * qw + qx * qx + qy * qy + qz * qz);
    double sine = (qw * qy - qz * qx) / half_norm2;
    sine = -1.0 > sine ? -1.0 : sine; /* min(max(sine, -1.0), 1.0) */
    sine = 1.0 < sine ? 1.0 : sine;
    double out[12] = {east, north, -down, v, u, -d,
                      atan2(qw * qx + qy * qz, half_norm2 - (qx * qx + qy * qy)), asin(sine),
                      atan2(qw * qz + qx * qy, half_norm2 - (qy * qy + qz * qz)), p, -q, -r};
    memcpy(values, out, sizeof out);
    return 1;
}

/* setpoint_from_message with every field used (type_mask 0): values = time [s], position
 * (3), velocity (3), acceleration (3), yaw, yaw rate, world ENU. */
static int read_setpoint(const uint8_t *m, double *values) {
    if (m[52] != FRAME_LOCAL_NED || m[48] != 0 || m[49] != 0) return 0;
    double f[11];
    for (int i = 0; i < 11; i++) {
        f[i] = get_f32(m + 4 + 4 * i);
        if (!isfinite(f[i])) return 0;
    }
    double out[12] = {get_u32(m) / 1000.0, f[1], f[0], -f[2], f[4], f[3], -f[5],
                      f[7], f[6], -f[8], YAW_OFFSET_RAD - f[9], -f[10]};
    memcpy(values, out, sizeof out);
    return 1;
}

/* actuator_from_message: values = the 4 fractions, lockstep flag, armed bit. */
static int read_actuator(const uint8_t *m, double *values) {
    for (int i = 0; i < ROTORS; i++) {
        values[i] = get_f32(m + 16 + 4 * i);
        if (!(0.0 <= values[i] && values[i] <= 1.0)) return 0;
    }
    values[4] = (get_u64(m + 8) & LOCKSTEP_FLAG) ? 1.0 : 0.0;
    values[5] = (m[80] & MODE_ARMED) ? 1.0 : 0.0;
    return 1;
}

/* internals_from_message for QCS_CTRL, array id 1: values = INTERNALS_LAYOUT's 11. */
static int read_internals(const uint8_t *m, double *values) {
    if (m[8] != INTERNALS_ARRAY_ID || m[9] != 0) return 0;
    if (memcmp(m + 10, INTERNALS_NAME, sizeof INTERNALS_NAME - 1) != 0) return 0;
    if (m[10 + sizeof INTERNALS_NAME - 1] != 0) return 0;
    for (int i = 0; i < INTERNALS_LEN; i++) values[i] = get_f32(m + 20 + 4 * i);
    return 1;
}

/* read_packet and the reader of its type in one: for data[0:length] holding one unsigned,
 * well-formed step message with a good CRC whose content reads plainly, its message id, and
 * in out: source system, target system (0 where the type has none) (u32), time_usec
 * (time_boot_ms for a setpoint) (u64), then the values of the readers above (f64, 12 at
 * most). 0 otherwise (out is then undefined). */
EXPORT int qc_read(const uint8_t *data, int length, uint8_t *out) {
    if (length < HEADER_BYTES + CRC_BYTES || data[0] != MAGIC || data[2] != 0) return 0;
    int payload_bytes = data[1];
    uint32_t msg_id = data[7] | (uint32_t)data[8] << 8 | (uint32_t)data[9] << 16;
    int full_bytes = 0;
    int crc_extra = crc_extra_of(msg_id, &full_bytes);
    if (crc_extra < 0 || payload_bytes != length - HEADER_BYTES - CRC_BYTES ||
        payload_bytes > full_bytes)
        return 0;
    uint16_t crc = (uint16_t)(data[length - 2] | data[length - 1] << 8);
    if (qc_crc(data + 1, HEADER_BYTES - 1 + payload_bytes, crc_extra) != crc) return 0;
    uint8_t m[DEBUG_BYTES]; /* the largest of the four; MAVLink 2 cut the trailing zeros */
    memset(m, 0, sizeof m);
    memcpy(m, data + HEADER_BYTES, (size_t)payload_bytes);
    double values[12] = {0.0};
    uint64_t time = get_u64(m);
    uint32_t target = 0;
    int plain = 0;
    switch (msg_id) {
    case ODOMETRY_ID: plain = read_odometry(m, values); break;
    case SETPOINT_ID:
        time = get_u32(m);
        target = m[50];
        plain = read_setpoint(m, values);
        break;
    case ACTUATOR_ID: plain = read_actuator(m, values); break;
    case DEBUG_ID: plain = read_internals(m, values); break;
    }
    if (!plain) return 0;
    put_u32(out, data[5]);
    put_u32(out + 4, target);
    put_u64(out + 8, time);
    for (int i = 0; i < 12; i++) put_f64(out + 16 + 8 * i, values[i]);
    return (int)msg_id;
}
