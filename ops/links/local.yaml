# local: a perfect link (no delay, no loss). For development and for unit-speed tests.
# Copy any file in ops/links/ to make your own profile; every field is documented in
# shared/link_profile.py. "up" is ground -> flight, "down" is flight -> ground; "defaults"
# applies to both, and a key written under up/down replaces the default for that direction.
description: Perfect link, no delay, no loss, no bandwidth cap.
defaults:
  delay_s: 0.0
