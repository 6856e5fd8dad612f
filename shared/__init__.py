"""The wire protocol both sides speak: messages, codec, signing, bundles, clock, keys."""
