"""lashgate emulator: a hardware-in-the-loop stand-in for geared drives with backlash."""
