// amrlab USB relay (seed sec. 4.1, Fig. 4): the micro:bit on the laptop's USB port.
// Reads host frames from USB serial (docs/protocol.md: "$seq,TYPE,args*CRC16\n"), answers
// each one, and forwards robot commands by radio as packets of at most 18 bytes, one every
// RADIO_GAP_MS at most (a receiver's radio queue holds 4 packets and drops the rest).
// Newer motor commands for a robot replace one still waiting, so the queue cannot grow.

const RADIO_GROUP = 42 // must match robot.ts; change both to run two labs side by side
const RADIO_GAP_MS = 6
const MAX_LINE = 95
const PKT_MAGIC = 0xa7
const PKT_MOTORS = 1
const PKT_STOP = 2
const PKT_LED = 3
const MAX_ROBOTS = 8
const E_BAD_FRAME = 1
const E_UNKNOWN_TYPE = 2
const E_BAD_ARGUMENT = 3
const E_UNKNOWN_ROBOT = 4
const E_UNSUPPORTED = 5

let pendingStop = false
let pendingMotors: Buffer[] = []
let pendingLeds: Buffer[] = []
let nextRobot = 0
let lastSendMs = -1000
let radioSeq = 0

function crc16(s: string): number {
    let crc = 0xffff
    for (let i = 0; i < s.length; i++) {
        crc = crc ^ ((s.charCodeAt(i) & 0xff) << 8)
        for (let b = 0; b < 8; b++) {
            if (crc & 0x8000) {
                crc = ((crc << 1) ^ 0x1021) & 0xffff
            } else {
                crc = (crc << 1) & 0xffff
            }
        }
    }
    return crc
}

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

const HEX = "0123456789ABCDEF"

function hex4(n: number): string {
    return HEX.charAt((n >> 12) & 15) + HEX.charAt((n >> 8) & 15) + HEX.charAt((n >> 4) & 15) + HEX.charAt(n & 15)
}

function reply(seq: number, body: string): void {
    const b = seq + "," + body
    serial.writeString("$" + b + "*" + hex4(crc16(b)) + "\n")
}

// A canonical unsigned decimal (no sign, no leading zero) up to max, or -1.
function parseUint(s: string, max: number): number {
    if (s.length == 0 || s.length > 10 || (s.length > 1 && s.charAt(0) == "0")) {
        return -1
    }
    let v = 0
    for (let i = 0; i < s.length; i++) {
        const c = s.charCodeAt(i)
        if (c < 48 || c > 57) {
            return -1
        }
        v = v * 10 + (c - 48)
    }
    return v <= max ? v : -1
}

// A canonical signed decimal in -bound..bound ("-0" refused), or NaN-free sentinel -100000.
const BAD_INT = -100000
function parseInt16(s: string, bound: number): number {
    if (s.length > 0 && s.charAt(0) == "-") {
        const v = parseUint(s.substr(1, s.length - 1), bound)
        return v > 0 ? -v : BAD_INT
    }
    const u = parseUint(s, bound)
    return u < 0 ? BAD_INT : u
}

function bodyCharOk(c: number): boolean {
    return (c >= 48 && c <= 57) || (c >= 65 && c <= 90) || c == 44 || c == 45
}

function hexValue(c: number): number {
    if (c >= 48 && c <= 57) return c - 48
    if (c >= 65 && c <= 70) return c - 55
    return -1
}

function motorPacket(robot: number, left: number, right: number): Buffer {
    const p = pins.createBuffer(9)
    p[0] = PKT_MAGIC
    p[1] = PKT_MOTORS
    p[2] = robot
    p[3] = radioSeq & 0xff
    p.setNumber(NumberFormat.Int16LE, 4, left)
    p.setNumber(NumberFormat.Int16LE, 6, right)
    p[8] = crc8(p, 8)
    return p
}

function ledPacket(robot: number, r: number, g: number, b: number): Buffer {
    const p = pins.createBuffer(8)
    p[0] = PKT_MAGIC
    p[1] = PKT_LED
    p[2] = robot
    p[3] = radioSeq & 0xff
    p[4] = r
    p[5] = g
    p[6] = b
    p[7] = crc8(p, 7)
    return p
}

function stopPacket(): Buffer {
    const p = pins.createBuffer(5)
    p[0] = PKT_MAGIC
    p[1] = PKT_STOP
    p[2] = 0xff
    p[3] = radioSeq & 0xff
    p[4] = crc8(p, 4)
    return p
}

// One host line (without "\n"): check, answer, queue its radio packet.
function handleLine(line: string): void {
    if (line.length > 0 && line.charAt(line.length - 1) == "\r") {
        line = line.substr(0, line.length - 1)
    }
    const n = line.length
    if (n == 0) return
    if (n > MAX_LINE || n < 9 || line.charAt(0) != "$" || line.charAt(n - 5) != "*") {
        reply(0, "E," + E_BAD_FRAME)
        return
    }
    let found = 0
    for (let i = n - 4; i < n; i++) {
        const h = hexValue(line.charCodeAt(i))
        if (h < 0) {
            reply(0, "E," + E_BAD_FRAME)
            return
        }
        found = found * 16 + h
    }
    const body = line.substr(1, n - 6)
    for (let i = 0; i < body.length; i++) {
        if (!bodyCharOk(body.charCodeAt(i))) {
            reply(0, "E," + E_BAD_FRAME)
            return
        }
    }
    if (crc16(body) != found) {
        reply(0, "E," + E_BAD_FRAME)
        return
    }
    const f = body.split(",")
    const seq = parseUint(f[0], 65535)
    if (seq < 0 || f.length < 2 || f[1].length != 1) {
        reply(0, "E," + E_BAD_FRAME)
        return
    }
    const t = f[1]
    const args = f.length - 2
    if (t == "M") {
        const robot = args == 3 ? parseUint(f[2], 255) : -1
        const left = args == 3 ? parseInt16(f[3], 255) : BAD_INT
        const right = args == 3 ? parseInt16(f[4], 255) : BAD_INT
        if (robot < 0 || left == BAD_INT || right == BAD_INT) {
            reply(seq, "E," + E_BAD_ARGUMENT)
        } else if (robot >= MAX_ROBOTS) {
            reply(seq, "E," + E_UNKNOWN_ROBOT)
        } else {
            radioSeq++
            pendingMotors[robot] = motorPacket(robot, left, right)
            reply(seq, "A")
        }
    } else if (t == "S") {
        if (args != 0) {
            reply(seq, "E," + E_BAD_ARGUMENT)
        } else {
            radioSeq++
            pendingStop = true
            pendingMotors = []
            reply(seq, "A")
        }
    } else if (t == "L") {
        const robot = args == 4 ? parseUint(f[2], 255) : -1
        const r = args == 4 ? parseUint(f[3], 255) : -1
        const g = args == 4 ? parseUint(f[4], 255) : -1
        const b = args == 4 ? parseUint(f[5], 255) : -1
        if (robot < 0 || r < 0 || g < 0 || b < 0) {
            reply(seq, "E," + E_BAD_ARGUMENT)
        } else if (robot >= MAX_ROBOTS) {
            reply(seq, "E," + E_UNKNOWN_ROBOT)
        } else {
            radioSeq++
            pendingLeds[robot] = ledPacket(robot, r, g, b)
            reply(seq, "A")
        }
    } else if (t == "P") {
        if (args != 0) {
            reply(seq, "E," + E_BAD_ARGUMENT)
        } else {
            reply(seq, "R," + input.runningTime() + "," + RADIO_GROUP)
        }
    } else if (t == "T" || t == "W" || t == "A" || t == "R" || t == "D" || t == "E") {
        // T (lockstep tick) and W (place a robot) are the emulator's; real cars are put
        // at their start by hand.
        reply(seq, "E," + E_UNSUPPORTED)
    } else {
        reply(seq, "E," + E_UNKNOWN_TYPE)
    }
}

// Send at most one radio packet, if RADIO_GAP_MS passed since the last: stop first, then
// motor commands (robots in turn), then LED colours. Returns whether it sent.
function pumpRadio(now: number): boolean {
    if (now - lastSendMs < RADIO_GAP_MS) return false
    let p: Buffer = null
    if (pendingStop) {
        pendingStop = false
        p = stopPacket()
    } else {
        for (let i = 0; i < MAX_ROBOTS && p == null; i++) {
            const k = (nextRobot + i) % MAX_ROBOTS
            if (pendingMotors[k]) {
                p = pendingMotors[k]
                pendingMotors[k] = null
                nextRobot = (k + 1) % MAX_ROBOTS
            }
        }
        for (let k = 0; k < MAX_ROBOTS && p == null; k++) {
            if (pendingLeds[k]) {
                p = pendingLeds[k]
                pendingLeds[k] = null
            }
        }
    }
    if (p == null) return false
    radio.sendBuffer(p)
    lastSendMs = now
    return true
}

serial.redirectToUSB()
serial.setBaudRate(BaudRate.BaudRate115200)
serial.setRxBufferSize(128)
radio.setGroup(RADIO_GROUP)
radio.setTransmitPower(7)
basic.showString("R")

serial.onDataReceived(serial.delimiters(Delimiters.NewLine), function () {
    handleLine(serial.readUntil(serial.delimiters(Delimiters.NewLine)))
})

basic.forever(function () {
    // Up to three packets per pass, RADIO_GAP_MS apart.
    for (let i = 0; i < 3; i++) {
        if (!pumpRadio(input.runningTime())) break
        basic.pause(RADIO_GAP_MS)
    }
})
