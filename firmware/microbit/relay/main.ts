// amrlab USB relay (seed sec. 4.1, Fig. 4): the micro:bit on the laptop's USB port.
// Reads host frames from USB serial (docs/protocol.md: "$seq,TYPE,args*CRC16\n"), answers
// each one, forwards robot commands by radio (one packet every RADIO_GAP_MS at most: a
// receiver's radio queue holds 4 packets and drops the rest) and the cars' heartbeats to
// the host. Newer motor commands for a robot replace one still waiting, so the queue
// cannot grow.
//
// Serial input is drained with our own line splitter, never serial.readUntil: CODAL's
// readUntil, called when its buffer holds no newline (a full buffer drops the newline, but
// the newline event still fires), sleeps and then forgets the delimiters, so the
// newline event never fires again and the relay goes deaf for good.

const RADIO_GROUP = 42 // must match robot/main.ts; change both to run two labs side by side
const DEFAULT_BAND = 76 // 2476 MHz; must match robot/main.ts (docs/protocol.md, "Radio band")
const MAX_BAND = 83
const RADIO_GAP_MS = 6
const STOP_REPEATS = 3
const BAND_REPEATS = 3
const BEACON_MS = 1000
const MAX_LINE = 95
const RX_BUFFER = 254 // the largest both V1 (DAL) and V2 (CODAL) accept
const TX_BUFFER = 254
const OUTBOX_MAX = 24
const MAX_ROBOTS = 8
const PKT_MAGIC = 0xa7
const PKT_MOTORS = 1
const PKT_STOP = 2
const PKT_LEDS = 3
const PKT_HEARTBEAT = 4
const PKT_BAND = 5
const E_BAD_FRAME = 1
const E_UNKNOWN_TYPE = 2
const E_BAD_ARGUMENT = 3
const E_UNKNOWN_ROBOT = 4
const E_UNSUPPORTED = 5

let stopsLeft = 0
let stopSeq = 0
let bandsLeft = 0
let band = DEFAULT_BAND // the band the radio is on
let bandWanted = DEFAULT_BAND // the band the host asked for (reported in pongs)
let nextBeaconMs = 0
let pendingMotors: Buffer[] = []
let pendingLeds: Buffer[] = []
let nextRobot = 0
let outSeq = 0
let radioSeq = 0
// The link token: chosen at power-up, in every packet; cars obey only the relay whose
// token they took (robot/main.ts).
const TOKEN = randint(1, 65535)

// ---- checksums and numbers ----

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

// A canonical signed decimal in -bound..bound ("-0" refused), or BAD_INT.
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

// ---- serial output: one writer at a time ----

// CODAL's serial.send returns at once, sending nothing, while another fiber's send is
// still copying into a full transmit buffer; so every frame goes through this queue and
// whichever fiber finds it idle writes them all, in order.
let outbox: string[] = []
let writing = false

function emit(frame: string, droppable: boolean): void {
    if (droppable && outbox.length >= OUTBOX_MAX) return
    outbox.push(frame)
    if (writing) return
    writing = true
    while (outbox.length > 0) {
        serial.writeString(outbox.shift())
    }
    writing = false
}

function frameOf(seq: number, body: string): string {
    const b = seq + "," + body
    return "$" + b + "*" + hex4(crc16(b)) + "\n"
}

function reply(seq: number, body: string): void {
    emit(frameOf(seq, body), false)
}

// ---- radio packets ----

// Packets: magic, type, link token (2), robot (0xff: all), payload, crc8.
function packet(type: number, robot: number, len: number): Buffer {
    const p = pins.createBuffer(len)
    p[0] = PKT_MAGIC
    p[1] = type
    p.setNumber(NumberFormat.UInt16LE, 2, TOKEN)
    p[4] = robot
    return p
}

function seal(p: Buffer): Buffer {
    p[p.length - 1] = crc8(p, p.length - 1)
    return p
}

// The radio sequence is stamped when the packet goes out (send), so a car can drop one
// that is not newer than the last it applied.
function motorPacket(robot: number, seq: number, left: number, right: number): Buffer {
    const p = packet(PKT_MOTORS, robot, 14)
    p.setNumber(NumberFormat.UInt16LE, 5, seq)
    p.setNumber(NumberFormat.Int16LE, 7, left)
    p.setNumber(NumberFormat.Int16LE, 9, right)
    return p
}

function ledPacket(robot: number, rgb: number[]): Buffer {
    const p = packet(PKT_LEDS, robot, 12)
    for (let i = 0; i < 6; i++) p[5 + i] = rgb[i]
    return seal(p)
}

function stopPacket(seq: number): Buffer {
    const p = packet(PKT_STOP, 0xff, 8)
    p.setNumber(NumberFormat.UInt16LE, 5, seq)
    return seal(p)
}

function bandPacket(b: number): Buffer {
    const p = packet(PKT_BAND, 0xff, 7)
    p[5] = b
    return seal(p)
}

// ---- host frames ----

// Parse `count` unsigned fields from f[2] on, each at most max; null if any is bad.
function uints(f: string[], count: number, max: number): number[] {
    if (f.length != count + 2) return null
    const out: number[] = []
    for (let i = 0; i < count; i++) {
        const v = parseUint(f[2 + i], max)
        if (v < 0) return null
        out.push(v)
    }
    return out
}

// One host line (without "\n"): check, answer, queue its radio packets.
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
    handleFrame(seq, f[1], f)
}

function handleFrame(seq: number, t: string, f: string[]): void {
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
            pendingMotors[robot] = motorPacket(robot, seq, left, right)
            reply(seq, "A")
        }
    } else if (t == "S") {
        if (args != 0) {
            reply(seq, "E," + E_BAD_ARGUMENT)
        } else {
            // Repeated: one lost packet must not leave a car driving.
            stopsLeft = STOP_REPEATS
            stopSeq = seq
            pendingMotors = []
            reply(seq, "A")
        }
    } else if (t == "L" || t == "C") {
        // L: both marker LEDs one colour; C: LED 0 (front) and LED 1 (rear) apart.
        const v = uints(f, t == "L" ? 4 : 7, 255)
        if (v == null) {
            reply(seq, "E," + E_BAD_ARGUMENT)
        } else if (v[0] >= MAX_ROBOTS) {
            reply(seq, "E," + E_UNKNOWN_ROBOT)
        } else {
            const rgb = t == "L" ? [v[1], v[2], v[3], v[1], v[2], v[3]] : v.slice(1, 7)
            pendingLeds[v[0]] = ledPacket(v[0], rgb)
            reply(seq, "A")
        }
    } else if (t == "F") {
        const v = uints(f, 1, MAX_BAND)
        if (v == null) {
            reply(seq, "E," + E_BAD_ARGUMENT)
        } else {
            if (v[0] != bandWanted) {
                // Tell the cars on the old band first, then move (pumpRadio).
                bandWanted = v[0]
                bandsLeft = BAND_REPEATS
            }
            reply(seq, "A")
        }
    } else if (t == "P") {
        if (args != 0) {
            reply(seq, "E," + E_BAD_ARGUMENT)
        } else {
            reply(seq, "R," + input.runningTime() + "," + RADIO_GROUP + "," + bandWanted)
        }
    } else if (t == "T" || t == "W" || t == "A" || t == "R" || t == "D" || t == "E" || t == "H") {
        // T (lockstep tick) and W (place a robot) are the emulator's; real cars are put
        // at their start by hand. The rest only ever travel to the host.
        reply(seq, "E," + E_UNSUPPORTED)
    } else {
        reply(seq, "E," + E_UNKNOWN_TYPE)
    }
}

// ---- serial input: our own line splitter ----

const lineBuf = pins.createBuffer(MAX_LINE)
let lineLen = 0
let lineBad = false // over-long, or a byte that no frame holds
let draining = false

function takeByte(c: number): void {
    if (c == 10) {
        if (lineBad) {
            reply(0, "E," + E_BAD_FRAME)
        } else if (lineLen > 0) {
            handleLine(lineBuf.slice(0, lineLen).toString())
        }
        lineLen = 0
        lineBad = false
        return
    }
    if (c == 36) {
        // '$' only ever starts a frame. Whatever came before it on this line lost its
        // newline (a full receive buffer drops bytes): refuse it and start again here.
        if (lineLen > 0 || lineBad) reply(0, "E," + E_BAD_FRAME)
        lineLen = 0
        lineBad = false
    }
    if (lineBad) return
    if (lineLen >= MAX_LINE || (c < 32 && c != 13) || c > 126) {
        lineBad = true
        return
    }
    lineBuf[lineLen] = c
    lineLen++
}

// Take everything the receive buffer holds. Called on each newline event and each loop
// pass; a second caller while the first is answering (its write may sleep) returns at once.
function drainSerial(): void {
    if (draining) return
    draining = true
    while (true) {
        const chunk = serial.readBuffer(0)
        if (chunk.length == 0) break
        for (let i = 0; i < chunk.length; i++) takeByte(chunk[i])
    }
    draining = false
}

// ---- radio out: at most one packet per call ----

// A motor packet's radio sequence and checksum, as it goes out.
function stamp(p: Buffer): Buffer {
    radioSeq = (radioSeq + 1) % 65536
    p.setNumber(NumberFormat.UInt16LE, 11, radioSeq)
    return seal(p)
}

function send(p: Buffer): void {
    radio.sendBuffer(p[1] == PKT_MOTORS ? stamp(p) : p)
}

// Stop first, then a band change, then motor commands (robots in turn), then LED
// colours, then the band beacon. Returns whether it sent.
function pumpRadio(now: number): boolean {
    if (stopsLeft > 0) {
        stopsLeft--
        send(stopPacket(stopSeq))
        return true
    }
    if (bandsLeft > 0) {
        bandsLeft--
        send(bandPacket(bandWanted))
        if (bandsLeft == 0) {
            band = bandWanted
            radio.setFrequencyBand(band)
        }
        return true
    }
    for (let i = 0; i < MAX_ROBOTS; i++) {
        const k = (nextRobot + i) % MAX_ROBOTS
        if (pendingMotors[k]) {
            const p = pendingMotors[k]
            pendingMotors[k] = null
            nextRobot = (k + 1) % MAX_ROBOTS
            send(p)
            return true
        }
    }
    for (let k = 0; k < MAX_ROBOTS; k++) {
        if (pendingLeds[k]) {
            const p = pendingLeds[k]
            pendingLeds[k] = null
            send(p)
            return true
        }
    }
    if (now >= nextBeaconMs) {
        // Keeps the cars on our band; a car that fell back to the default band after a
        // silence hears the copy sent there.
        nextBeaconMs = now + BEACON_MS
        send(bandPacket(band))
        if (band != DEFAULT_BAND) {
            radio.setFrequencyBand(DEFAULT_BAND)
            send(bandPacket(band))
            radio.setFrequencyBand(band)
        }
        return true
    }
    return false
}

// ---- radio in: heartbeats from the cars ----

// Heartbeat: magic, type, token (2), id, applied seq (2), serial (4), firmware version,
// crc8 of the marker colours, battery (2), crc8. Only our cars' (our token).
function handlePacket(p: Buffer): void {
    if (p.length != 16 || p[0] != PKT_MAGIC || p[1] != PKT_HEARTBEAT || crc8(p, 15) != p[15]) return
    if (p.getNumber(NumberFormat.UInt16LE, 2) != TOKEN || p[4] >= MAX_ROBOTS) return
    const seq = p.getNumber(NumberFormat.UInt16LE, 5)
    const serialHex = hex4(p.getNumber(NumberFormat.UInt16LE, 9)) + hex4(p.getNumber(NumberFormat.UInt16LE, 7))
    const battery = p.getNumber(NumberFormat.UInt16LE, 13)
    outSeq = (outSeq + 1) % 65536
    // Droppable: a full queue means the host is not reading, and the next beat comes soon.
    emit(
        frameOf(outSeq, "H," + p[4] + "," + seq + "," + battery + "," + serialHex + "," + p[11] + "," + p[12]),
        true
    )
}

// ---- start ----

serial.redirectToUSB()
serial.setBaudRate(BaudRate.BaudRate115200)
serial.setRxBufferSize(RX_BUFFER)
serial.setTxBufferSize(TX_BUFFER)
radio.setGroup(RADIO_GROUP)
radio.setFrequencyBand(DEFAULT_BAND)
radio.setTransmitPower(7)
basic.showString("R")

serial.onDataReceived(serial.delimiters(Delimiters.NewLine), function () {
    drainSerial()
})

radio.onReceivedBuffer(function (receivedBuffer: Buffer) {
    handlePacket(receivedBuffer)
})

loops.everyInterval(RADIO_GAP_MS, function () {
    drainSerial()
    pumpRadio(input.runningTime())
})
