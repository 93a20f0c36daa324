// amrlab robot: the micro:bit on a Tiny:bit car (seed sec. 4.1). Takes radio packets from
// relay.ts, drives the motors through the Tiny:bit's controller at I2C address 0x01
// (write [0x02, left forward, left back, right forward, right back], each 0-255), sets
// the two RGB marker LEDs (NeoPixels on P12, the colours the camera tracks, seed Table 1),
// and stops its motors when no valid command came for WATCHDOG_MS.
//
// Set ROBOT_ID before flashing: 0 for the AMR, 1, 2, ... for the dynamic obstacles.

const ROBOT_ID = 0
const RADIO_GROUP = 42 // must match relay.ts
const WATCHDOG_MS = 250 // checked every ~20 ms: motors are off within 300 ms
const TINYBIT_ADDR = 0x01
const TINYBIT_MOTORS = 0x02
const PKT_MAGIC = 0xa7
const PKT_MOTORS = 1
const PKT_STOP = 2
const PKT_LED = 3

let lastCommandMs = 0
let moving = false
const marker = neopixel.create(DigitalPin.P12, 2, NeoPixelMode.RGB)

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
    b[0] = TINYBIT_MOTORS
    b[1] = clamp255(left)
    b[2] = clamp255(-left)
    b[3] = clamp255(right)
    b[4] = clamp255(-right)
    pins.i2cWriteBuffer(TINYBIT_ADDR, b)
    moving = left != 0 || right != 0
}

// One radio packet; anything malformed or for another robot is ignored.
function handlePacket(p: Buffer, now: number): void {
    if (p.length < 5 || p.length > 18 || p[0] != PKT_MAGIC) return
    const len = p[1] == PKT_MOTORS ? 9 : p[1] == PKT_STOP ? 5 : p[1] == PKT_LED ? 8 : 0
    if (len == 0 || p.length != len || crc8(p, len - 1) != p[len - 1]) return
    if (p[1] == PKT_STOP) {
        setMotors(0, 0)
        lastCommandMs = now
        return
    }
    if (p[2] != ROBOT_ID) return
    if (p[1] == PKT_MOTORS) {
        const left = p.getNumber(NumberFormat.Int16LE, 4)
        const right = p.getNumber(NumberFormat.Int16LE, 6)
        if (left < -255 || left > 255 || right < -255 || right > 255) return
        setMotors(left, right)
        lastCommandMs = now
    } else {
        marker.showColor(neopixel.rgb(p[4], p[5], p[6]))
    }
}

function watchdog(now: number): void {
    if (moving && now - lastCommandMs >= WATCHDOG_MS) {
        setMotors(0, 0)
    }
}

radio.setGroup(RADIO_GROUP)
setMotors(0, 0)
marker.showColor(neopixel.rgb(0, 0, 0))
basic.showNumber(ROBOT_ID)

radio.onReceivedBuffer(function (receivedBuffer: Buffer) {
    handlePacket(receivedBuffer, input.runningTime())
})

basic.forever(function () {
    watchdog(input.runningTime())
})
