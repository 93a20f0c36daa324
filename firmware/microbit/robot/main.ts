// amrlab robot: the micro:bit on a Tiny:bit car (seed sec. 4.1). One build serves every
// car: its id is chosen at run time with the buttons (B: next, A: previous; shown on the
// LED matrix, "?" until chosen) and, as the core has no flash storage on both V1 and V2,
// chosen again after each power-up; the host can also map the car's serial number (sent
// in every heartbeat) to an id.
//
// Only our relay drives it: every packet carries the relay's link token; the car takes
// the token of the first beacon it hears after power-up (or after FALLBACK_MS without its
// relay, stopped) and ignores every packet with another (a stop excepted: stopping is
// always safe). Motor packets carry the relay's radio sequence; one not newer than the
// last applied is dropped. The LED matrix goes dark when the host lights the markers (a
// run starts: the id digit must not look like a marker to the camera) and shows the id
// again after IDLE_SHOW_MS without a command.
//
// Takes radio packets from relay/main.ts; drives the motors through the Tiny:bit's
// controller at I2C address 0x01 (register 0x02: [left forward, left back, right forward,
// right back], each 0-255); sets the two RGB marker LEDs the camera tracks (WS2812 on P12,
// seed sec. 4.3, Table 1) and keeps the RGB headlight (register 0x01: [r, g, b]) dark so it
// cannot be taken for a marker; stops its motors when no valid command came for
// WATCHDOG_MS; sends a heartbeat (its id, the host seq of the last motion command it
// applied, its serial number, the firmware version and a checksum of the marker colours
// it shows, so the host can confirm them) about every HEARTBEAT_MS.

const RADIO_GROUP = 42 // must match relay/main.ts
const DEFAULT_BAND = 76 // must match relay/main.ts
const MAX_BAND = 83
const MAX_ROBOTS = 8
const NO_ID = -1
const WATCHDOG_MS = 250 // checked every ~20 ms: motors are off within 300 ms
const HEARTBEAT_MS = 190 // plus 0-20 ms of jitter, so cars that start together drift apart
const FALLBACK_MS = 3000 // this long without the relay: back to the default band
const IDLE_SHOW_MS = 5000 // this long without a command: the id shows again
const FIRMWARE_VERSION = 2 // the host's ready check asks for it (docs/protocol.md)
const NO_TOKEN = -1
const TINYBIT_ADDR = 0x01
const REG_HEADLIGHT = 0x01
const REG_MOTORS = 0x02
const PKT_MAGIC = 0xa7
const PKT_MOTORS = 1
const PKT_STOP = 2
const PKT_LEDS = 3
const PKT_HEARTBEAT = 4
const PKT_BAND = 5
// The Tiny:bit cannot measure its battery (no sense line to the micro:bit, and the core
// has no supply-voltage API), so heartbeats say 0, "not measured".
const BATTERY_UNKNOWN = 0

let robotId = NO_ID
let lastSeq = 0
let lastCommandMs = 0
let lastRelayMs = 0
let moving = false
let band = DEFAULT_BAND
let nextBeatMs = 0
let token = NO_TOKEN
let lastRadioSeq = -1 // the relay's sequence of the last motor packet applied
let matrixDark = false
const markerBuf = pins.createBuffer(6)
const markerRgb = pins.createBuffer(6) // as the host sent them: front r, g, b, rear r, g, b

function crc8(buf: Buffer, len: number): number {
    let crc = 0
    for (let i = 0; i < len; i++) {
        crc = crc ^ buf[i]
        for (let b = 0; b < 8; b++) {
            if (crc & 0x80) {
                crc = ((crc << 1) ^ 0x07) & 0xff
            } else {
                crc = (crc << 1) & 0xff
            }
        }
    }
    return crc
}

function clamp255(v: number): number {
    return v < 0 ? 0 : v > 255 ? 255 : v
}

// Wheel commands in -255..255: the sign picks the forward or the backward channel.
function setMotors(left: number, right: number): void {
    const b = pins.createBuffer(5)
    b[0] = REG_MOTORS
    b[1] = clamp255(left)
    b[2] = clamp255(-left)
    b[3] = clamp255(right)
    b[4] = clamp255(-right)
    pins.i2cWriteBuffer(TINYBIT_ADDR, b)
    moving = left != 0 || right != 0
}

function setHeadlight(r: number, g: number, b: number): void {
    const buf = pins.createBuffer(4)
    buf[0] = REG_HEADLIGHT
    buf[1] = r
    buf[2] = g
    buf[3] = b
    pins.i2cWriteBuffer(TINYBIT_ADDR, buf)
}

// WS2812 LEDs take green, red, blue per LED, LED 0 first in the chain.
function setMarkers(p: Buffer, at: number): void {
    for (let i = 0; i < 6; i++) markerRgb[i] = p[at + i]
    for (let k = 0; k < 2; k++) {
        markerBuf[3 * k] = p[at + 3 * k + 1]
        markerBuf[3 * k + 1] = p[at + 3 * k]
        markerBuf[3 * k + 2] = p[at + 3 * k + 2]
    }
    light.sendWS2812Buffer(markerBuf, DigitalPin.P12)
}

function showId(): void {
    matrixDark = false
    if (robotId == NO_ID) {
        basic.showString("?")
    } else {
        basic.showNumber(robotId)
    }
}

// A new id stops the car: the commands it was following were another robot's.
function chooseId(step: number): void {
    if (robotId == NO_ID) {
        robotId = step > 0 ? 0 : MAX_ROBOTS - 1
    } else {
        robotId = (robotId + step + MAX_ROBOTS) % MAX_ROBOTS
    }
    setMotors(0, 0)
    showId()
}

// Packets: magic, type, link token (2), robot (0xff: all), payload, crc8.
function packetLength(type: number): number {
    if (type == PKT_MOTORS) return 14
    if (type == PKT_LEDS) return 12
    if (type == PKT_STOP) return 8
    if (type == PKT_BAND) return 7
    return 0
}

// Whether a is newer than b in 16-bit sequence arithmetic.
function newer(a: number, b: number): boolean {
    const d = (a - b + 65536) % 65536
    return d > 0 && d < 32768
}

// One radio packet; anything malformed, of another relay or for another robot is ignored.
function handlePacket(p: Buffer, now: number): void {
    if (p.length < 7 || p[0] != PKT_MAGIC) return
    const len = packetLength(p[1])
    if (len == 0 || p.length != len || crc8(p, len - 1) != p[len - 1]) return
    const tok = p.getNumber(NumberFormat.UInt16LE, 2)
    if (p[1] == PKT_STOP) {
        // Anyone may stop a car.
        setMotors(0, 0)
        if (tok == token) {
            lastSeq = p.getNumber(NumberFormat.UInt16LE, 5)
            lastCommandMs = now
        }
        return
    }
    if (tok != token) {
        // A beacon binds a car that has none, or has not heard its relay for a while.
        const free = token == NO_TOKEN || now - lastRelayMs >= FALLBACK_MS
        if (p[1] != PKT_BAND || !free) return
        token = tok
        lastRadioSeq = -1
        setMotors(0, 0)
    }
    lastRelayMs = now
    if (p[1] == PKT_BAND) {
        if (p[5] <= MAX_BAND && p[5] != band) {
            band = p[5]
            radio.setFrequencyBand(band)
        }
        return
    }
    if (robotId == NO_ID || p[4] != robotId) return
    if (p[1] == PKT_MOTORS) {
        const left = p.getNumber(NumberFormat.Int16LE, 7)
        const right = p.getNumber(NumberFormat.Int16LE, 9)
        const radioSeq = p.getNumber(NumberFormat.UInt16LE, 11)
        if (left < -255 || left > 255 || right < -255 || right > 255) return
        // An old packet (a repeat, or one overtaken by a newer) is dropped.
        if (lastRadioSeq >= 0 && !newer(radioSeq, lastRadioSeq)) return
        lastRadioSeq = radioSeq
        setMotors(left, right)
        lastSeq = p.getNumber(NumberFormat.UInt16LE, 5)
        lastCommandMs = now
    } else {
        setMarkers(p, 5)
        lastCommandMs = now
        if (!matrixDark) {
            basic.clearScreen()
            matrixDark = true
        }
    }
}

function watchdog(now: number): void {
    if (moving && now - lastCommandMs >= WATCHDOG_MS) {
        setMotors(0, 0)
    }
    if (matrixDark && now - lastCommandMs >= IDLE_SHOW_MS) {
        showId()
    }
}

// The relay beacons every second; silence means it went away (or moved without us), and
// it beacons on the default band too.
function fallBack(now: number): void {
    if (band != DEFAULT_BAND && now - lastRelayMs >= FALLBACK_MS) {
        band = DEFAULT_BAND
        radio.setFrequencyBand(band)
        lastRelayMs = now
    }
}

// Heartbeat: magic, type, token (2), id, applied seq (2), serial (4), firmware version,
// crc8 of the marker colours, battery (2), crc8.
function heartbeat(now: number): void {
    if (robotId == NO_ID || token == NO_TOKEN || now < nextBeatMs) return
    nextBeatMs = now + HEARTBEAT_MS + randint(0, 20)
    const p = pins.createBuffer(16)
    p[0] = PKT_MAGIC
    p[1] = PKT_HEARTBEAT
    p.setNumber(NumberFormat.UInt16LE, 2, token)
    p[4] = robotId
    p.setNumber(NumberFormat.UInt16LE, 5, lastSeq)
    p.setNumber(NumberFormat.Int32LE, 7, control.deviceSerialNumber())
    p[11] = FIRMWARE_VERSION
    p[12] = crc8(markerRgb, 6)
    p.setNumber(NumberFormat.UInt16LE, 13, BATTERY_UNKNOWN)
    p[15] = crc8(p, 15)
    radio.sendBuffer(p)
}

radio.setGroup(RADIO_GROUP)
radio.setFrequencyBand(DEFAULT_BAND)
radio.setTransmitPower(7)
setMotors(0, 0)
setHeadlight(0, 0, 0)
markerBuf.fill(0)
light.sendWS2812Buffer(markerBuf, DigitalPin.P12)
showId()

input.onButtonPressed(Button.A, function () {
    chooseId(-1)
})
input.onButtonPressed(Button.B, function () {
    chooseId(1)
})

radio.onReceivedBuffer(function (receivedBuffer: Buffer) {
    handlePacket(receivedBuffer, input.runningTime())
})

basic.forever(function () {
    const now = input.runningTime()
    watchdog(now)
    fallBack(now)
    heartbeat(now)
})
