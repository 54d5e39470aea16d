# Run from the repository root. Writes assets/images/logo.png: a drone-show logo (a crescent moon, a star and a wave),
# drawn from simple shapes, RGBA, transparent background.
import math, struct, zlib
S = 2  # scale: 480 x 280 px, about 27k lit pixels (enough for 10,000 drones)
W, H = 240 * S, 140 * S
px = [[(0, 0, 0, 0)] * W for _ in range(H)]
def put(x, y, c):
    if 0 <= x < W and 0 <= y < H: px[y][x] = c
# crescent: disc minus shifted disc
cx, cy, r = 70 * S, 70 * S, 52 * S
for y in range(H):
    for x in range(W):
        d1 = math.hypot(x - cx, y - cy)
        d2 = math.hypot(x - (cx + 24 * S), y - (cy - 14 * S))
        if d1 <= r and d2 > r * 0.86:
            t = (y - (cy - r)) / (2 * r)
            put(x, y, (255, int(200 - 80 * t), int(60 + 40 * t), 255))
# five-pointed star
sx, sy, R, ri = 170 * S, 52 * S, 36 * S, 15 * S
pts = []
for k in range(10):
    a = -math.pi / 2 + k * math.pi / 5
    rr = R if k % 2 == 0 else ri
    pts.append((sx + rr * math.cos(a), sy + rr * math.sin(a)))
def inside(x, y, poly):
    c = False
    j = len(poly) - 1
    for i in range(len(poly)):
        xi, yi = poly[i]; xj, yj = poly[j]
        if (yi > y) != (yj > y) and x < (xj - xi) * (y - yi) / (yj - yi) + xi: c = not c
        j = i
    return c
for y in range(H):
    for x in range(W):
        if inside(x + 0.5, y + 0.5, pts):
            put(x, y, (120, 200, 255, 255))
# a wave under the star
for x in range(120 * S, 236 * S):
    t = (x - 120 * S) / (116 * S)
    yc = (112 + 9 * math.sin(t * 2 * math.pi)) * S
    for y in range(int(yc) - 5 * S, int(yc) + 6 * S):
        put(x, y, (int(60 + 180 * t), 90, int(255 - 100 * t), 255))
raw = b''.join(b'\x00' + b''.join(struct.pack('4B', *p) for p in row) for row in px)
def chunk(t, d): return struct.pack('>I', len(d)) + t + d + struct.pack('>I', zlib.crc32(t + d) & 0xffffffff)
png = b'\x89PNG\r\n\x1a\n' + chunk(b'IHDR', struct.pack('>IIBBBBB', W, H, 8, 6, 0, 0, 0)) + chunk(b'IDAT', zlib.compress(raw, 9)) + chunk(b'IEND', b'')
open('assets/images/logo.png', 'wb').write(png)
lit = sum(1 for row in px for p in row if p[3] > 0)
print('lit pixels', lit)
