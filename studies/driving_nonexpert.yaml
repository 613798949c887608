schema_version: 1
name: driving_nonexpert
title: "Non-expert driving study (QuickLAP, Sec. VI-B)"
# What the participant sees first; the window title shows none of this (only "Study session").
welcome: >-
  Welcome, and thank you for taking part. You will teach a robot car how to drive, by taking
  over when it does something you do not like and by telling it why. There are no right or
  wrong answers: we are testing the robot, not you.
consent: >-
  You have signed the consent form. You can take a break or stop at any time without giving
  a reason: just tell the experimenter. Press Enter when you are ready to begin.
description: >-
  The paper's within-subjects study with non-experts (N = 15 there): a steering wheel with
  pedals, spoken words transcribed by Whisper, three blocks per participant, each pairing one
  environment (CP, CPC-3, CPC-4) with one algorithm (pHRI, QuickLAP Language Only, QuickLAP)
  in a counterbalanced order; each block shows the desired driving, then the participant
  corrects the car with the wheel while speaking, then watches what it learned; a closing
  questionnaire (Bajcsy et al.'s constructs on a 7-point scale, from the paper's Table of
  questionnaire items) and a forced-choice ranking by algorithm code.
# A wheel and pedals are a pygame joystick. The axes of a Logitech wheel on Linux; check
# yours with `qlap play driving/c --input joystick` and change them here if they differ.
input: joystick
joystick_axes: "right=0,gas=2p,brake=3p"
speech: true
backend: openai
grace: 0.5
words_wait: 3.0
familiarisation:
  # "until they were comfortable controlling the car in environment C"
  scenario: driving/c
  method: phri
  instructions: >-
    Practice: drive the car yourself whenever you like, with {controls}, to get a feel for
    them. Nothing here is scored. Press Esc when you are comfortable.
conditions: [phri, language-only, quicklap]
scenarios: [driving/cp, driving/cpc3, driving/cpc4]
pairing: rotate
stages:
  demonstration: true
  observation: true
instructions:
  demonstration: >-
    Watch: this is how we want the car to drive. Afterwards, teach the robot car to drive
    like this.
  # {controls} and {say_why} are filled in from the input actually used (a wheel and
  # speech here; the keyboard and typing under --input keyboard --no-speech).
  corrections: >-
    The robot car now drives on its own. Whenever it does something you do not want, take
    over with {controls}, and {say_why}. It learns from both.
  observation: >-
    Watch how the car drives with what it learned from you.
questionnaire:
  scale: 7
  ranking: true
  notes: true
  items:
    - {construct: understandability, text: "The robot understood how I wanted to do the task."}
    - {construct: understandability, text: "The robot learned from my corrections."}
    - {construct: ease_of_use, text: "The robot required minimal corrections."}
    - {construct: ease_of_use, text: "I had to keep correcting the robot.", negative: true}
    - {construct: predictability, text: "It was easy to anticipate how the robot would respond to my corrections."}
    - {construct: predictability, text: "The robot's response to my corrections surprised me.", negative: true}
    - {construct: collaborativity, text: "The robot worked with me to complete the task."}
    - {construct: collaborativity, text: "The robot did not collaborate with me to complete the task.", negative: true}
