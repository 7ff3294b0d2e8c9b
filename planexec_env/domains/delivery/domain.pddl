; Robot Delivery: a fleet of robots fetches orders from machines and delivers them.
; A much simplified version of the RoboCup Logistics League domain used in
; "Robust Execution of Deterministic Plans in Non-deterministic Environments".
(define (domain robot_delivery)
  (:requirements :strips :typing :equality :negative-preconditions
                 :durative-actions :numeric-fluents :timed-initial-literals)
  (:types
    robot waypoint - object
    machine - waypoint)
  (:predicates
    (robot_at ?r - robot ?w - waypoint)
    (localised ?r - robot)
    (machine_on ?m - machine)
    (carrying_order ?r - robot)
    (delivery_destination ?w - waypoint)
    (unload_requested ?r - robot ?w - waypoint)
    (order_delivered ?w - waypoint)
    (charging_station ?w - waypoint)
    (machine_broken ?m - machine))  ; a fault (paper 001's experiments): cannot be switched on
  (:functions
    (distance ?from ?to - waypoint)
    (battery ?r - robot)
    (battery_capacity ?r - robot)
    (energy_per_distance))

  (:durative-action goto_waypoint
    :parameters (?r - robot ?from ?to - waypoint)
    :duration (= ?duration (distance ?from ?to))
    :condition (and
      (at start (robot_at ?r ?from))
      (at start (localised ?r))
      (over all (localised ?r))
      (at start (>= (battery ?r) (* (energy_per_distance) (distance ?from ?to)))))
    :effect (and
      (at start (not (robot_at ?r ?from)))
      (at start (decrease (battery ?r) (* (energy_per_distance) (distance ?from ?to))))
      (at end (robot_at ?r ?to))))

  (:durative-action localise
    :parameters (?r - robot ?w - waypoint)
    :duration (= ?duration 5)
    :condition (and
      (at start (robot_at ?r ?w))
      (over all (robot_at ?r ?w)))
    :effect (at end (localised ?r)))

  (:durative-action switch_machine_on
    :parameters (?r - robot ?m - machine)
    :duration (= ?duration 5)
    :condition (and
      (at start (robot_at ?r ?m))
      (over all (robot_at ?r ?m))
      (at start (not (machine_on ?m)))
      (at start (not (machine_broken ?m))))
    :effect (at end (machine_on ?m)))

  (:durative-action wait_load_at_machine
    :parameters (?r ?helper - robot ?m - machine)
    :duration (= ?duration 15)
    :condition (and
      (at start (not (= ?r ?helper)))
      (at start (machine_on ?m))
      (over all (machine_on ?m))
      (at start (robot_at ?r ?m))
      (over all (robot_at ?r ?m))
      (at start (robot_at ?helper ?m))
      (over all (robot_at ?helper ?m))
      (at start (not (carrying_order ?r))))
    :effect (at end (carrying_order ?r)))

  (:durative-action ask_unload
    :parameters (?r - robot ?w - waypoint)
    :duration (= ?duration 5)
    :condition (and
      (at start (robot_at ?r ?w))
      (over all (robot_at ?r ?w))
      (at start (carrying_order ?r))
      (at start (delivery_destination ?w)))
    :effect (at end (unload_requested ?r ?w)))

  (:durative-action wait_unload
    :parameters (?r - robot ?w - waypoint)
    :duration (= ?duration 15)
    :condition (and
      (at start (unload_requested ?r ?w))
      (at start (robot_at ?r ?w))
      (over all (robot_at ?r ?w))
      (at start (carrying_order ?r))
      (over all (delivery_destination ?w)))
    :effect (and
      (at end (not (unload_requested ?r ?w)))
      (at end (not (carrying_order ?r)))
      (at end (order_delivered ?w))))

  (:durative-action recharge
    :parameters (?r - robot ?w - waypoint)
    :duration (= ?duration 10)
    :condition (and
      (at start (charging_station ?w))
      (at start (robot_at ?r ?w))
      (over all (robot_at ?r ?w)))
    :effect (at end (assign (battery ?r) (battery_capacity ?r))))
)
